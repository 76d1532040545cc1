"""Double pole balancing: physics, batched recurrent networks, Gruau's fitness, tests.

Shared by ``benchmarks/dpv.py`` (Markov, with velocities) and ``benchmarks/dpnv.py``
(non-Markov, without velocities).

Physics: Wieland's (1991) equations for a cart with two hinged poles, exactly as in
the NEAT C++ reference code (Stanley, ``experiments.cpp``: ``CartPole::step`` and
``rk4``, the code behind Stanley & Miikkulainen 2002, section 4.2), itself taken from
Gomez & Miikkulainen's ESP code:

* cart 1 kg; long pole 0.1 kg, half-length 0.5 m; short pole 0.01 kg, half-length
  0.05 m (1 m and 0.1 m long); g = 9.8 m/s^2; pole hinge friction mu_p = 2e-6; no cart
  friction (NEAT's code has none); 4th-order Runge-Kutta with tau = 0.01 s;
* the network acts every 2 integration steps (0.02 s: 100,000 steps are the "30
  minutes" of simulated time of Gruau et al. 1996 and the NEAT paper);
* force F = 10 N * (2 * out - 1), continuous, from the single sigmoid output (NEAT's
  code: ``force = (action - 0.5) * FORCE_MAG * 2``);
* failure when |x| > 2.4 m or either pole leaves +-36 degrees;
* standard start: long pole at 0.07 rad (about 4 degrees), everything else 0.

Network inputs are scaled as in NEAT's code: x / 4.8, x_dot / 2, theta / 0.52,
theta_dot / 2 (0.52 rad = 30 degrees).  NEAT's code also feeds a constant 0.5
input; our genomes have their own bias node (1.0), so no extra input is given.

Networks: :class:`NetworkBatch` steps many genomes at once with one batched
mat-vec per time step; its semantics are those of
:class:`neat_brain.network.RecurrentNetwork` (every neuron updated once per step
from the previous step's activations, inputs and bias at the current step's value),
which ``test/test_double_pole.py`` checks step by step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from neat_brain.evaluators import EvalResult

GRAVITY = -9.8              # NEAT's code: negative, used as g * sin(theta) below
CART_MASS = 1.0
POLE_MASS = (0.1, 0.01)
HALF_LENGTH = (0.5, 0.05)
POLE_FRICTION = 0.000002
FORCE_MAG = 10.0
TAU = 0.01
STEPS_PER_ACTION = 2
TRACK_LIMIT = 2.4
ANGLE_LIMIT = 36.0 * math.pi / 180.0
STANDARD_START = (0.0, 0.0, 0.07, 0.0, 0.0, 0.0)   # x, x_dot, th1, th1_dot, th2, th2_dot
SCALE_MARKOV = (4.8, 2.0, 0.52, 2.0, 0.52, 2.0)
MARKOV_INPUTS = (0, 1, 2, 3, 4, 5)
NON_MARKOV_INPUTS = (0, 2, 4)          # cart position and the two pole angles
# the 625 generalisation starts (Gruau et al. 1996; NEAT's code): x, x_dot, th1, th1_dot
# at 0.05, 0.25, 0.5, 0.75, 0.95 of the ranges +-2.16 m, +-1.35 m/s, +-3.6 deg, +-8.6 deg/s
GRID_FRACTIONS = (0.05, 0.25, 0.5, 0.75, 0.95)
GRID_HALF_RANGES = (2.16, 1.35, 0.06283152, 0.15009752)


# ---------------------------------------------------------------- physics

def derivatives(state, force, lib=np):
    """d(state)/dt for a state tuple of 6 floats or 6 arrays (``lib``: math or numpy)."""
    x_acc_num = force
    mass = CART_MASS
    parts = []
    for i in (0, 1):
        theta, theta_dot = state[2 + 2 * i], state[3 + 2 * i]
        cos, sin = lib.cos(theta), lib.sin(theta)
        ml = HALF_LENGTH[i] * POLE_MASS[i]
        friction = POLE_FRICTION * theta_dot / ml
        g_sin = GRAVITY * sin
        x_acc_num = x_acc_num + ml * theta_dot * theta_dot * sin \
            + 0.75 * POLE_MASS[i] * cos * (friction + g_sin)
        mass = mass + POLE_MASS[i] * (1.0 - 0.75 * cos * cos)
        parts.append((cos, g_sin, friction))
    x_acc = x_acc_num / mass
    th_acc = [-0.75 * (x_acc * cos + g_sin + friction) / HALF_LENGTH[i]
              for i, (cos, g_sin, friction) in enumerate(parts)]
    return (state[1], x_acc, state[3], th_acc[0], state[5], th_acc[1])


def rk4(state, force, lib=np, tau=TAU):
    """One 4th-order Runge-Kutta step of ``tau`` seconds under a constant force."""
    k1 = derivatives(state, force, lib)
    k2 = derivatives(tuple(s + 0.5 * tau * k for s, k in zip(state, k1)), force, lib)
    k3 = derivatives(tuple(s + 0.5 * tau * k for s, k in zip(state, k2)), force, lib)
    k4 = derivatives(tuple(s + tau * k for s, k in zip(state, k3)), force, lib)
    return tuple(s + tau / 6.0 * (a + 2.0 * b + 2.0 * c + d)
                 for s, a, b, c, d in zip(state, k1, k2, k3, k4))


def act(state, out, lib=np):
    """One control step: force 10 N (2 out - 1), held for 2 RK4 steps of 0.01 s."""
    force = FORCE_MAG * (2.0 * out - 1.0)
    for _ in range(STEPS_PER_ACTION):
        state = rk4(state, force, lib)
    return state


def _derivatives_scalar(x_dot, th1, th1_dot, th2, th2_dot, force):
    """:func:`derivatives` unrolled for plain floats (same formulas, about 3x faster)."""
    c1, s1, c2, s2 = math.cos(th1), math.sin(th1), math.cos(th2), math.sin(th2)
    (m1, m2), (l1, l2) = POLE_MASS, HALF_LENGTH
    f1, f2 = POLE_FRICTION * th1_dot / (m1 * l1), POLE_FRICTION * th2_dot / (m2 * l2)
    g1, g2 = GRAVITY * s1, GRAVITY * s2
    x_acc = ((force + m1 * l1 * th1_dot * th1_dot * s1 + 0.75 * m1 * c1 * (f1 + g1)
              + m2 * l2 * th2_dot * th2_dot * s2 + 0.75 * m2 * c2 * (f2 + g2))
             / (CART_MASS + m1 * (1.0 - 0.75 * c1 * c1) + m2 * (1.0 - 0.75 * c2 * c2)))
    return (x_dot, x_acc, th1_dot, -0.75 * (x_acc * c1 + g1 + f1) / l1,
            th2_dot, -0.75 * (x_acc * c2 + g2 + f2) / l2)


def rk4_scalar(s, force, tau=TAU):
    """:func:`rk4` for a tuple of 6 floats."""
    h = 0.5 * tau
    a = _derivatives_scalar(*s[1:], force)
    b = _derivatives_scalar(*[u + h * v for u, v in zip(s[1:], a[1:])], force)
    c = _derivatives_scalar(*[u + h * v for u, v in zip(s[1:], b[1:])], force)
    d = _derivatives_scalar(*[u + tau * v for u, v in zip(s[1:], c[1:])], force)
    return tuple(u + tau / 6.0 * (p + 2.0 * q + 2.0 * r + w)
                 for u, p, q, r, w in zip(s, a, b, c, d))


def act_scalar(state, out):
    """:func:`act` for a tuple of 6 floats."""
    force = FORCE_MAG * (2.0 * out - 1.0)
    for _ in range(STEPS_PER_ACTION):
        state = rk4_scalar(state, force)
    return state


def failed(state):
    """Tell (elementwise) where the cart left the track or a pole passed 36 degrees."""
    return ((abs(state[0]) > TRACK_LIMIT) | (abs(state[2]) > ANGLE_LIMIT)
            | (abs(state[4]) > ANGLE_LIMIT))


def observe(state, inputs):
    """Network inputs: the chosen state variables, scaled as in NEAT's code."""
    return [state[i] / SCALE_MARKOV[i] for i in inputs]


def jiggle(state):
    """|x| + |x_dot| + |theta1| + |theta1_dot| (Gruau's damping term, raw SI units)."""
    return abs(state[0]) + abs(state[1]) + abs(state[2]) + abs(state[3])


def generalisation_starts() -> np.ndarray:
    """Return the 625 standard starts (5^4 grid), shape (625, 6), short pole at rest."""
    values = [[(2.0 * f - 1.0) * h for f in GRID_FRACTIONS] for h in GRID_HALF_RANGES]
    grid = np.array(np.meshgrid(*values, indexing="ij")).reshape(4, -1).T
    return np.hstack([grid, np.zeros((len(grid), 2))])


# ---------------------------------------------------------------- Gruau's fitness

def gruau_fitness(steps: int, jiggles, trial: int = 1000) -> float:
    """0.1 t/1000 + 0.9 f2, f2 = 0 below 100 steps else 0.75 / sum of the last 100 jiggles.

    ``jiggles``: the damping term of each balanced step, in order (at least the
    last 100 of them when ``steps`` >= 100).
    """
    f1 = steps / trial
    if steps < 100:
        return 0.1 * f1
    return 0.1 * f1 + 0.9 * 0.75 / float(np.sum(jiggles[steps - 100:steps]))


# ---------------------------------------------------------------- networks

def _node_order(genome) -> list[int]:
    """Node order of ``RecurrentNetwork``: inputs, bias, outputs, hidden ids sorted."""
    return [*genome.input_ids, genome.bias_id, *genome.output_ids, *sorted(genome.hidden_ids)]


class NetworkBatch:
    """Many recurrent networks (one output each used) stepped together, zero-padded."""

    def __init__(self, genomes, num_inputs: int):
        orders = [_node_order(g) for g in genomes]
        size = max(len(o) for o in orders)
        first = num_inputs + 1
        self.num_inputs = num_inputs
        self.weights = np.zeros((len(genomes), size - first, size))
        self.slopes = np.array([float(g.slope) for g in genomes])[:, None]
        for row, (genome, order) in enumerate(zip(genomes, orders)):
            index = {node: i for i, node in enumerate(order)}
            for gene in genome.connections.values():
                if gene.enabled:
                    self.weights[row, index[gene.out_node] - first,
                                 index[gene.in_node]] += gene.weight
        self.state = np.zeros((len(genomes), size))
        self.state[:, num_inputs] = 1.0

    def keep(self, rows: np.ndarray) -> None:
        """Drop every network but ``rows`` (indices or a mask)."""
        self.weights, self.slopes, self.state = (
            self.weights[rows], self.slopes[rows], self.state[rows])

    def step(self, inputs: np.ndarray) -> np.ndarray:
        """Map inputs (n, I) to the first output (n,): one synchronous update of every neuron."""
        n = self.num_inputs
        self.state[:, :n] = inputs
        net = np.matmul(self.weights, self.state[:, :, None])[:, :, 0]
        z = np.clip(self.slopes * net, -500.0, 500.0)
        self.state[:, n + 1:] = 1.0 / (1.0 + np.exp(-z))
        return self.state[:, n + 1].copy()


# ---------------------------------------------------------------- episodes

@dataclass
class Episodes:
    """Outcome of :func:`run_episodes`: steps balanced per row, jiggles if recorded."""

    steps: np.ndarray
    jiggles: np.ndarray | None


def run_episodes(genomes, starts, max_steps: int, inputs=NON_MARKOV_INPUTS,
                 record_jiggle: bool = False, scalar_below: int = 3,
                 give_up_after: int | None = None) -> Episodes:
    """Run genome ``i`` from ``starts[i]`` (shape (n, 6)) until failure or ``max_steps``.

    All rows advance together; finished rows are dropped when a quarter of the
    batch has finished, and the last few (fewer than ``scalar_below``) continue
    one by one with scalar arithmetic, which is faster for long lone survivors.
    With ``give_up_after``, the run stops once more rows than that have failed
    (the rest then count as failed at that step too).
    """
    starts = np.asarray(starts, dtype=np.float64)
    count = len(genomes)
    net = NetworkBatch(genomes, len(inputs))
    state = tuple(starts[:, j].copy() for j in range(6))
    rows = np.arange(count)
    steps = np.full(count, max_steps, dtype=np.int64)
    jiggles = np.zeros((max_steps, count)) if record_jiggle else None
    alive = np.ones(count, dtype=bool)
    for t in range(max_steps):
        if alive.sum() < scalar_below:
            _finish_scalar(net, state, rows, alive, t, max_steps, inputs, steps, jiggles)
            break
        out = net.step(np.stack(observe(state, inputs), axis=1))
        new = act(state, out)
        down = failed(new) & alive
        steps[rows[down]] = t
        alive &= ~down
        state = tuple(np.where(alive, a, b) for a, b in zip(new, state))
        if jiggles is not None:
            jiggles[t, rows[alive]] = jiggle(state)[alive]
        if alive.sum() < 0.75 * len(rows):
            rows, state, alive = _compact(net, rows, state, alive)
        if not alive.any() or _gave_up(steps, max_steps, give_up_after, rows, alive, t):
            break
    return Episodes(steps, jiggles)


def _gave_up(steps, max_steps, give_up_after, rows, alive, t) -> bool:
    """Stop early: too many rows have failed already; the live ones end at ``t + 1``."""
    if give_up_after is None or np.sum(steps < max_steps) <= give_up_after:
        return False
    steps[rows[alive]] = t + 1
    return True


def _compact(net, rows, state, alive):
    """Keep only the rows still balancing."""
    net.keep(alive)
    return rows[alive], tuple(s[alive] for s in state), alive[alive]


def _finish_scalar(net, state, rows, alive, t0, max_steps, inputs, steps, jiggles):
    """Continue the few live rows one at a time, in plain floats."""
    n = net.num_inputs
    for j in np.flatnonzero(alive):
        weights, slope, act_state = net.weights[j], float(net.slopes[j, 0]), net.state[j].copy()
        s = tuple(float(v[j]) for v in state)
        row = rows[j]
        for t in range(t0, max_steps):
            act_state[:n] = observe(s, inputs)
            z = np.clip(slope * (weights @ act_state), -500.0, 500.0)
            act_state[n + 1:] = 1.0 / (1.0 + np.exp(-z))
            s = act_scalar(s, float(act_state[n + 1]))
            if failed(s):
                steps[row] = t
                break
            if jiggles is not None:
                jiggles[t, row] = jiggle(s)


def single_episode(genome, start=STANDARD_START, max_steps=1000,
                   inputs=NON_MARKOV_INPUTS) -> int:
    """Count the steps one genome balances from ``start`` (at most ``max_steps``)."""
    return int(run_episodes([genome], [start], max_steps, inputs).steps[0])


def generalisation_score(genome, inputs=NON_MARKOV_INPUTS, max_steps: int = 1000,
                         give_up_after: int | None = None) -> int:
    """How many of the 625 standard starts the genome balances for ``max_steps`` steps.

    With ``give_up_after`` the count stops (low) once more starts than that failed:
    ``give_up_after=425`` answers "at least 200?" exactly and sooner.
    """
    starts = generalisation_starts()
    result = run_episodes([genome] * len(starts), starts, max_steps, inputs,
                          give_up_after=give_up_after)
    return int(np.sum(result.steps >= max_steps))


# ---------------------------------------------------------------- evaluators

class MarkovEvaluator:
    """DPV: fitness = steps balanced from the standard start, up to ``max_steps``."""

    def __init__(self, max_steps: int = 100_000):
        self.max_steps = max_steps

    def evaluate(self, genomes):
        """Fitness = steps balanced (the goal: ``max_steps``)."""
        starts = np.tile(STANDARD_START, (len(genomes), 1))
        steps = run_episodes(genomes, starts, self.max_steps, MARKOV_INPUTS).steps
        return [EvalResult(float(s), {"steps": int(s)}) for s in steps]


class GruauEvaluator:
    """DPNV: Gruau's damping fitness; ``is_solution`` tests the generation's best genomes.

    A tested genome is a solution when it balances ``solve_steps`` steps from the
    standard start and keeps both poles up for ``trial_steps`` steps from at least
    ``min_starts`` of the 625 grid starts.  ``test_top=1`` (the paper's rule) tests
    only the generation champion, the first genome of highest fitness (the
    engine's own rule); ``test_top=k`` tests the k best (ties: evaluation order)
    that balanced the trial, and the solution is the first of the passing ones in
    evaluation order.  The tests are not NEAT evaluations: they do not change any
    fitness, and ``Population.solution.evaluations`` counts genomes scored only.

    ``test_species=True`` tests instead the best genome of each species (those that
    balanced the trial): candidates as different as the population holds.  With
    ``record_top`` as well, the top-k rules are recorded beside it (a genome in both
    sets is tested once), so one run tells when either rule, or both together, stop.

    ``record_top=K`` (>= test_top) also tests the K best for the record only:
    ``first_solved[k]`` = (generation, evaluations) at which the ``test_top=k`` rule
    would have stopped, for every k <= K (evolution does not depend on the tests, so
    one run gives every rule's outcome up to the generation where this run stops).
    The grid test runs first because it is the cheaper of the two and both must
    pass (the verdict is the same in either order).
    """

    def __init__(self, trial_steps: int = 1000, solve_steps: int = 100_000,
                 min_starts: int = 200, test_top: int = 1, record_top: int | None = None,
                 test_species: bool = False):
        self.trial_steps, self.solve_steps, self.min_starts = trial_steps, solve_steps, min_starts
        self.test_top = test_top
        self.test_species = test_species
        self.species_of = None        # genome key -> species key, from attach()
        self.record_top = max(test_top, record_top or test_top)
        self.record_requested = record_top is not None
        self.winners: list = []
        self._verdicts: dict[int, bool] = {}
        self.generation, self.scored = -1, 0
        self.first_solved: dict[int, tuple[int, int]] = {}
        self.log = {"balanced_trial": 0, "generalised": 0, "failed_long": 0}

    def evaluate(self, genomes):
        """Gruau's fitness of one trial from the standard start; tests the best few."""
        starts = np.tile(STANDARD_START, (len(genomes), 1))
        episodes = run_episodes(genomes, starts, self.trial_steps, NON_MARKOV_INPUTS,
                                record_jiggle=True)
        fitness = [gruau_fitness(int(s), episodes.jiggles[:, i], self.trial_steps)
                   for i, s in enumerate(episodes.steps)]
        self.generation += 1
        before, self.scored = self.scored, self.scored + len(genomes)
        order = sorted(range(len(genomes)), key=lambda i: -fitness[i])   # stable
        self._verdicts = {}           # genome index -> passed, so no genome is tested twice
        if self.test_species:
            self.winners = self._test_species_champions(genomes, order, episodes.steps, before)
            if self.record_requested:
                self._test_top_k(genomes, order, episodes.steps, before)
                self._record_either()
        else:
            self.winners = self._test_top_k(genomes, order, episodes.steps, before)
        return [EvalResult(f, {"steps": int(s)}) for f, s in zip(fitness, episodes.steps)]

    def _test_top_k(self, genomes, order, steps, before) -> list:
        """Test the best few, record every top-k rule; return the test_top rule's winners."""
        unsolved = [k for k in range(1, self.record_top + 1) if k not in self.first_solved]
        depth = max(unsolved, default=self.test_top)
        passed = [(rank, i) for rank, i in enumerate(order[:depth], start=1)
                  if steps[i] >= self.trial_steps and self._passes_once(genomes, i)]
        for k in unsolved:
            indices = [i for rank, i in passed if rank <= k]
            if indices:
                self.first_solved[k] = (self.generation, before + min(indices) + 1)
        return [genomes[i] for rank, i in passed if rank <= self.test_top]

    def _record_either(self) -> None:
        """Record "species or top K": the sooner of the species and the top-K rules."""
        either = f"species or top {self.record_top}"
        stops = [self.first_solved[k] for k in ("species", self.record_top)
                 if k in self.first_solved]
        if stops and either not in self.first_solved:
            self.first_solved[either] = min(stops)

    def _passes_once(self, genomes, i) -> bool:
        """Test genome ``i`` with ``_passes``, at most once a generation."""
        if i not in self._verdicts:
            self._verdicts[i] = self._passes(genomes[i])
        return self._verdicts[i]

    def attach(self, population) -> None:
        """Read species membership from ``population`` (``test_species``)."""
        self.species_of = population.species_set.species_of

    def _test_species_champions(self, genomes, order, steps, before) -> list:
        """Test each species' best genome that balanced the trial; return those passing."""
        membership, seen, champions = self.species_of(), set(), []
        for i in order:
            species = membership.get(genomes[i].key)
            if species not in seen:
                seen.add(species)
                if steps[i] >= self.trial_steps:
                    champions.append(i)
        passed = [i for i in champions if self._passes_once(genomes, i)]
        if passed and "species" not in self.first_solved:
            self.first_solved["species"] = (self.generation, before + min(passed) + 1)
        return [genomes[i] for i in passed]

    def _passes(self, genome) -> bool:
        """Test one genome: >= min_starts grid starts for the trial, then the long run."""
        self.log["balanced_trial"] += 1
        give_up = len(generalisation_starts()) - self.min_starts
        if generalisation_score(genome, NON_MARKOV_INPUTS, self.trial_steps,
                                give_up) < self.min_starts:
            return False
        self.log["generalised"] += 1
        if single_episode(genome, STANDARD_START, self.solve_steps) < self.solve_steps:
            self.log["failed_long"] += 1
            return False
        return True

    def is_solution(self, genome) -> bool:
        """Tell whether ``genome`` is one of this generation's tested genomes that passed."""
        return any(genome is winner for winner in self.winners)


# ---------------------------------------------------------------- benchmark runs

@dataclass
class RunResult:
    """One evolutionary run: solved?, evaluations, generations, the champion's size."""

    seed: int
    solved: bool
    evaluations: int
    generations: int
    hidden: int | None = None
    enabled: int | None = None
    seconds: float = 0.0
    species: list | None = None          # species count per generation
    log: dict | None = None
    population: int = 0
    rules: dict | None = None            # test_top=k rule -> (generation, evaluations)
    restarts: int = 0                    # fresh starts (NeatConfig.restart_generations)


def run_neat(config, num_inputs: int, evaluator, seed: int, generations: int,
             threshold=None) -> RunResult:
    """One run of this engine; ``evaluator.is_solution`` (if any) is the goal."""
    import time
    from neat_brain.population import Population
    from neat_brain.reporters import FunctionReporter
    population = Population(config, num_inputs, 1, seed)
    if hasattr(evaluator, "attach"):
        evaluator.attach(population)
    species: list[int] = []
    counter = FunctionReporter(lambda pop, stats: species.append(stats["num_species"]))
    start = time.perf_counter()
    population.run(evaluator, generations, [counter], fitness_threshold=threshold,
                   is_solution=getattr(evaluator, "is_solution", None))
    seconds = time.perf_counter() - start
    log = dict(getattr(evaluator, "log", {}))
    rules = dict(getattr(evaluator, "first_solved", {})) or None
    size, solution = config.population_size, population.solution
    if solution is None:
        return RunResult(seed, False, population.total_evaluations, len(species),
                         seconds=seconds, species=species, log=log, population=size,
                         rules=rules, restarts=population.restarts)
    genome = solution.genome
    return RunResult(seed, True, solution.evaluations, solution.generation + 1,
                     genome.num_hidden(), genome.num_enabled(), seconds, species, log,
                     size, rules, population.restarts)


def _run_job(job: tuple) -> RunResult:
    """Run ``run_neat`` on one (config, inputs, evaluator, seed, gens, threshold) job."""
    return run_neat(*job)


def run_seeds(config, num_inputs: int, make_evaluator, seeds, generations: int,
              threshold=None, workers: int = 1):
    """Yield one ``RunResult`` per seed as each run finishes (a process pool if workers > 1).

    ``make_evaluator()`` gives each run its own evaluator.  With ``workers`` > 1 the
    runs finish in any order; the results do not depend on the number of workers.
    """
    jobs = [(config, num_inputs, make_evaluator(), seed, generations, threshold)
            for seed in seeds]
    if workers <= 1:
        for job in jobs:
            yield _run_job(job)
        return
    import multiprocessing
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        yield from pool.imap_unordered(_run_job, jobs)


def rule_results(results: list[RunResult]) -> dict[int, list[RunResult]]:
    """Return, per test_top=k rule, the runs as that rule would have ended them.

    Only for runs that recorded the rules; a run whose rule k did not pass within
    the run's generations counts as unsolved for that rule.  Ranks first, then the
    named rules ("species", "species or top K").
    """
    ranks = sorted({k for r in results for k in (r.rules or {})},
                   key=lambda k: (isinstance(k, str), str(k).zfill(4)))
    out = {}
    for k in ranks:
        out[k] = [RunResult(r.seed, k in r.rules, r.rules[k][1], r.rules[k][0] + 1,
                            population=r.population) if k in r.rules
                  else RunResult(r.seed, False, r.evaluations, r.generations,
                                 population=r.population)
                  for r in results if r.rules is not None]
    return out


def summarize(results: list[RunResult]) -> dict:
    """Success rate and evaluations over solved runs (as the NEAT paper counts them)."""
    solved = [r for r in results if r.solved]
    evals = sorted(r.evaluations for r in solved)
    return {"runs": len(results), "solved": len(solved),
            "mean": float(np.mean(evals)) if evals else None,
            "median": float(np.median(evals)) if evals else None,
            "worst": max(evals) if evals else None,
            "gens": float(np.mean([r.generations for r in solved])) if solved else None,
            "whole": (float(np.mean([r.generations * r.population for r in solved]))
                      if solved and all(r.population for r in solved) else None),
            "hidden": (float(np.mean([r.hidden for r in solved]))
                       if solved and all(r.hidden is not None for r in solved) else None),
            "seconds": float(np.mean([r.seconds for r in results])) if results else None}


def _fmt(value, digits: int = 0) -> str:
    """Format a number with thousands separators, '-' for None."""
    if value is None:
        return "-"
    return f"{value:,.{digits}f}"


def table(rows: list[tuple[str, dict]]) -> str:
    """Markdown table: one row per engine (or the paper)."""
    def runs(s):
        return "-" if s["runs"] is None else str(s["runs"])
    lines = ["| | runs | solved | mean evals | median | worst | mean gens | "
             "mean gens x pop | hidden | s/run |", "|" + "---|" * 10]
    for name, s in rows:
        lines.append(f"| {name} | {runs(s)} | {s['solved']} | {_fmt(s['mean'])} | "
                     f"{_fmt(s['median'])} | {_fmt(s['worst'])} | {_fmt(s['gens'], 1)} | "
                     f"{_fmt(s.get('whole'))} | {_fmt(s['hidden'], 2)} | "
                     f"{_fmt(s['seconds'], 0)} |")
    return "\n".join(lines)


def per_run_lines(results: list[RunResult]) -> str:
    """One line per run: seed, solved, evaluations, generations, test log."""
    return "\n".join(f"seed {r.seed}: solved={r.solved} evaluations={r.evaluations:,} "
                     f"generations={r.generations} hidden={r.hidden} {r.log or ''} "
                     f"({r.seconds:.0f} s)" + (f" restarts={r.restarts}" if r.restarts else "")
                     + (f" rules={r.rules}" if r.rules else "") for r in results)


def parse_overrides(pairs: list[str]) -> dict:
    """``key=value`` strings -> a dict, values parsed as YAML scalars."""
    import yaml
    out = {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        out[key.strip()] = yaml.safe_load(value)
    return out
