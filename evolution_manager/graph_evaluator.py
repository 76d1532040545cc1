"""An evaluator whose episodes run through sim/brain node pairs over DDS.

For each genome a free worker pair gets, in order: the genome (the brain's
``genome_json`` parameter, validated by the brain), a reset (the sim's
``biped/reset`` service, whose answer is the new episode id), and then the
episode runs in lockstep between sim and brain with no manager in the loop.
The sim enforces the termination rules that this manager pushed to it as
parameters, and publishes the episode's summary on ``biped/episode``; the
manager scores it with the same function as the in-process backend.

Start-up and restarts wait for events, not for discovery: a worker is ready
when each of its nodes has published its status (the ready signal) from the
process this manager started (its pid) or, for an external worker, from any
live instance.  Settings and genomes go to that instance (signed for it, with
the pair's secret) and are re-sent every ``resend_s`` until the node's status
acknowledges them, so a request lost to a dead process's leftover DDS entry
costs a re-send, not a request timeout.  Re-sending is harmless: the same
settings or genome again change nothing.

Authentication (msg_config.auth): a spawned pair gets a fresh secret at each
start; external workers and this manager read one from ``secret_file``.
Summaries and statuses without a valid MAC are ignored (and counted), and a
spawned worker's namespace that turns out to hold another process's nodes at
start-up is refused with the reason.

A pair that dies (its process exits) or hangs (no answer before its deadline)
is restarted and its genome goes back to the front of the queue; every genome
ends with a score, or the run stops with an error after ``max_attempts``.  An
external worker is not this manager's to restart: its genome goes back the same
way, and this manager renews its own readers of that worker (a fresh DDS reader
is matched anew, in case a discovery race left the old one deaf to a writer).  A
running episode's deadline is ``graph.episode_timeout_s`` (30 s when 0) after the
last progress its sim reported: the sim's status carries the episode's step about
every ``resend_period_s`` while it advances, so an episode of any length on a
machine of any speed lasts as long as it keeps moving.
"""

from __future__ import annotations

import json
import time
from collections import Counter, deque
from dataclasses import dataclass, field

from rcl_interfaces.srv import SetParametersAtomically
from rclpy.executors import SingleThreadedExecutor

from evolution_manager.biped_task import genome_payload, result_from_summary
from neat_brain.evaluators import EvalResult
from evolution_manager.workers import WorkerPair
from msg_config import auth, interrupts
from msg_config import ros as ros_contract
from msg_config.interface import SUMMARY_REJECT_COUNTS


MAX_FAILURES_IN_A_ROW = 5
AUTOMATIC_EPISODE_TIMEOUT_S = 30.0   # graph.episode_timeout_s 0: no progress for 30 s


class WorkerFailure(RuntimeError):
    """A genome could not be evaluated on any worker within max_attempts."""


def sim_parameters(config) -> dict:
    params = {}
    for prefix, section in (("sim", config.sim), ("episode", config.episode),
                            ("inputs", config.inputs)):
        params.update(ros_contract.section_to_parameters(section, prefix))
    params["telemetry_every"] = config.graph.telemetry_every
    return params


@dataclass
class _Worker:
    namespace: str
    pair: WorkerPair | None            # None for external workers
    external_secret: bytes | None = field(default=None, repr=False)
    set_brain: object = None
    set_sim: object = None
    reset: object = None
    state: str = "starting"            # starting, configuring, idle, loading, resetting, running
    job: int | None = None
    episode_id: str = ""
    deadline: float = 0.0
    progress_step: int = 0             # running: the last step the sim's status reported
    summaries: dict = field(default_factory=dict)
    generation: int = 0                # bumps on restart: late answers of the old one are ignored
    resend_at: float = 0.0             # configuring, loading: when to send again
    failures_in_a_row: int = 0
    instances: dict = field(default_factory=dict)   # role -> instance id of the live node
    awaiting: tuple = ("", 0)          # (role, counter): the ack this state waits for
    brain_rejects: dict = field(default_factory=dict)  # brain instance -> its reject totals
    told: set = field(default_factory=set)  # problems already said once
    payload: str = ""                  # loading: the genome JSON being sent
    subscriptions: dict = field(default_factory=dict)   # topic key -> this manager's reader

    @property
    def secret(self) -> bytes | None:
        return self.pair.secret if self.pair is not None else self.external_secret


class GraphEvaluator:
    """Evaluate genomes on worker pairs (spawned ones, with pairs, or external ones)."""

    def __init__(self, node, config, namespaces: list[str], pairs: list[WorkerPair] | None = None,
                 log=print, secret_file: str | None = None, resend_s: float = 0.5):
        self.node = node
        self.config = config
        self.log = log
        self.resend_s = resend_s
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        # Spawned and external sims alike get the run's settings as parameters.
        self.sim_params = sim_parameters(config)
        if secret_file is None:
            secret_file = getattr(config.graph, "secret_file", "")
        # External workers share the user's file; never this process's environment.
        external_secret = auth.load_secret(secret_file, env={})
        pair_by_ns = {p.namespace: p for p in pairs or []}
        self.workers = [self._make_worker(ns, pair_by_ns.get(ns), external_secret)
                        for ns in namespaces]
        self.restarts = 0
        self.counts: Counter = Counter()   # since start: drops, rejects (see last_counts)
        self.last_counts: dict = {}        # of the last evaluate() call
        self._counter = time.time_ns() // 1000  # settings counters only go up, across runs too
        self._fatal = ""
        for worker in self.workers:
            self._begin_start(worker, launch=False)

    # ------------------------------------------------------------------ set-up

    def _make_worker(self, namespace: str, pair, external_secret) -> _Worker:
        worker = _Worker(namespace=namespace, pair=pair, external_secret=external_secret)
        ns = namespace.rstrip("/")
        # Atomic sets: the `auth` parameter is checked together with what it signs.
        worker.set_brain = self.node.create_client(SetParametersAtomically,
                                                   f"{ns}/brain/set_parameters_atomically")
        worker.set_sim = self.node.create_client(SetParametersAtomically,
                                                 f"{ns}/sim/set_parameters_atomically")
        srv_type, srv_name = ros_contract.service("reset")
        worker.reset = self.node.create_client(srv_type, f"{ns}/{srv_name}")
        self._subscribe(worker)
        return worker

    def _subscribe(self, worker: _Worker) -> None:
        """(Re)create this manager's readers of the worker's summaries and statuses.

        A fresh reader is matched with the nodes' writers anew, and gets their last
        (latched) messages: the remedy, for an external worker, of a reader that a
        DDS discovery race left deaf (a spawned pair gets new writers instead).
        """
        for subscription in worker.subscriptions.values():
            self.node.destroy_subscription(subscription)
        ns = worker.namespace.rstrip("/")
        for key, callback in (("episode", self._on_episode), ("status", self._on_status)):
            msg_type, topic_name, qos = ros_contract.topic(key)
            worker.subscriptions[key] = self.node.create_subscription(
                msg_type, f"{ns}/{topic_name}", lambda msg, w=worker, f=callback: f(w, msg),
                ros_contract.keep_all(qos))

    def _begin_start(self, worker: _Worker, launch: bool) -> None:
        if launch and worker.pair is not None:
            worker.pair.start()
            worker.instances.clear()  # only the new processes' ready signals count
        worker.generation += 1
        worker.state = "starting"
        worker.awaiting = ("", 0)
        worker.deadline = time.monotonic() + self.config.graph.startup_timeout_s

    def _episode_timeout(self) -> float:
        """How long a running episode may go without progress (its sim's status says)."""
        configured = self.config.graph.episode_timeout_s
        return configured if configured > 0 else AUTOMATIC_EPISODE_TIMEOUT_S

    def use_world(self, config) -> None:
        """Score the next evaluate() call in this world (evolution_manager.worlds).

        Idle workers get its settings at once, and so do workers still configuring
        (a restart): their ack must be for these settings, not the last world's.  The
        settings act from the next reset, and a worker takes no genome before its sim
        has acknowledged them; a starting worker configures with them when it is up.
        """
        self.config = config
        params = sim_parameters(config)
        if params == self.sim_params:
            return
        self.sim_params = params
        for worker in self.workers:
            if worker.state in ("idle", "configuring"):
                worker.deadline = time.monotonic() + self.config.graph.request_timeout_s
                self._configure(worker)

    def _next_counter(self) -> int:
        self._counter += 1
        return self._counter

    # --------------------------------------------------------------- evaluation

    def evaluate(self, genomes, timeout_s: float | None = None) -> list[EvalResult]:
        """Score the genomes; ``timeout_s`` (None: no limit) bounds the whole call."""
        payloads = [json.dumps(genome_payload(g, self.config)) for g in genomes]
        queue = deque(range(len(genomes)))
        attempts = [0] * len(genomes)
        results: list[EvalResult | None] = [None] * len(genomes)
        self._results, self._queue = results, queue
        before = Counter(self.counts)
        give_up = None if timeout_s is None else time.monotonic() + timeout_s
        while any(r is None for r in results):
            interrupts.check()   # a Ctrl-C held while rclpy ran (msg_config.interrupts)
            if self._fatal:
                raise WorkerFailure(self._fatal)
            if give_up is not None and time.monotonic() > give_up:
                states = ", ".join(self._describe(w) for w in self.workers)
                raise WorkerFailure(f"the evaluation did not finish within {timeout_s} s "
                                    f"({states})")
            for worker in self.workers:
                self._poll(worker, payloads, attempts)
            self.executor.spin_once(timeout_sec=0.005)
        keys = set(SUMMARY_REJECT_COUNTS) | set(self.counts)
        self.last_counts = {k: self.counts[k] - before[k] for k in sorted(keys)}
        return results  # type: ignore[return-value]

    @staticmethod
    def _describe(worker: _Worker) -> str:
        """Where a worker is, for an error: its state, and in an episode the last step heard."""
        where = f"{worker.namespace} {worker.state}"
        if worker.state == "running":
            where += f" episode {worker.episode_id}, last step heard {worker.progress_step}"
        elif worker.awaiting[0]:
            where += f", waiting for the {worker.awaiting[0]}'s ack"
        return where

    def _poll(self, worker: _Worker, payloads, attempts) -> None:
        now = time.monotonic()
        if worker.pair is not None and worker.pair.processes and not worker.pair.alive():
            self._fail(worker, "a worker process exited")
            return
        if worker.state == "starting":
            self._poll_starting(worker, now)
            return
        if worker.state == "idle":
            if self._queue:
                job = self._queue.popleft()
                attempts[job] += 1
                if attempts[job] > self.config.graph.max_attempts:
                    raise WorkerFailure(f"genome #{job} failed on {attempts[job] - 1} attempts")
                self._load(worker, job, payloads[job])
            return
        if worker.state in ("configuring", "loading") and worker.resend_at < now \
                < worker.deadline:
            self._send(worker)
            return
        if now > worker.deadline:
            self._fail(worker, f"no answer in state '{worker.state}'")

    def _poll_starting(self, worker: _Worker, now: float) -> None:
        ready = ({"sim", "brain"} <= worker.instances.keys()
                 and all(c.service_is_ready() for c in (worker.set_brain, worker.set_sim,
                                                        worker.reset)))
        if ready and self._crowded(worker):
            return
        if ready:
            self._configure(worker)
        elif now > worker.deadline:
            self._fail(worker, "did not come up in time")

    def _configure(self, worker: _Worker) -> None:
        """Send the run's settings: the last step of start-up, under its deadline.

        Both nodes have said they are up (their status, from the processes this
        manager started), but this manager's client may still be matched only
        with a dead process's leftover DDS entry, where a request is lost: so the
        settings are re-sent every ``resend_s`` (twice is harmless) until the
        sim's status acknowledges them, or the start-up deadline runs out.
        """
        worker.state = "configuring"
        worker.awaiting = ("sim", self._counter + 1)
        self._send(worker)

    def _send(self, worker: _Worker) -> None:
        if worker.state == "configuring":
            self._request(worker, worker.set_sim, "sim", self.sim_params)
        else:
            self._request(worker, worker.set_brain, "brain", {"genome_json": worker.payload})

    def _request(self, worker: _Worker, client, role: str, values: dict) -> None:
        """Send a settings change signed for the node's live instance; its ack ends the wait."""
        worker.resend_at = time.monotonic() + self.resend_s
        params = ros_contract.signed_parameters(values, worker.secret,
                                                worker.instances.get(role, ""),
                                                self._next_counter())
        request = SetParametersAtomically.Request(parameters=[p.to_parameter_msg()
                                                              for p in params])
        gen, state = worker.generation, worker.state
        client.call_async(request).add_done_callback(
            lambda f, w=worker, g=gen, s=state: self._on_reply(w, g, s, f))

    def _on_reply(self, worker: _Worker, gen: int, state: str, future) -> None:
        if gen != worker.generation or worker.state != state or future.result() is None:
            return
        result = future.result().result
        if result.successful or result.reason.startswith(ros_contract.AUTH_REFUSAL):
            return  # taken: its ack follows; not authorized here (a stale instance): re-sent
        if state == "configuring":  # raised from the evaluate loop: callbacks must not raise
            self._fatal = f"{worker.namespace}/sim refused the run's settings: {result.reason}"
            return
        self._finish(worker, EvalResult(fitness=self.config.episode.fitness_eps,
                                        info={"reason": "genome_refused",
                                              "error": result.reason}))

    def _load(self, worker: _Worker, job: int, payload: str) -> None:
        worker.state, worker.job, worker.payload = "loading", job, payload
        worker.deadline = time.monotonic() + self.config.graph.request_timeout_s
        worker.awaiting = ("brain", self._counter + 1)
        self._send(worker)

    def _reset(self, worker: _Worker) -> None:
        worker.state = "resetting"
        worker.deadline = time.monotonic() + self.config.graph.request_timeout_s
        gen = worker.generation
        worker.reset.call_async(ros_contract.service("reset")[0].Request()).add_done_callback(
            lambda f, w=worker, g=gen: self._on_reset(w, g, f))

    def _on_reset(self, worker: _Worker, gen: int, future) -> None:
        if gen != worker.generation or worker.state != "resetting" or future.result() is None:
            return
        worker.episode_id = future.result().message
        worker.state = "running"
        worker.progress_step = 0
        worker.deadline = time.monotonic() + self._episode_timeout()
        summary = worker.summaries.pop(worker.episode_id, None)
        if summary is not None:  # the episode ended before the reset's answer arrived
            self._complete(worker, summary)

    # ------------------------------------------------------------ worker messages

    def _expected_signature(self, worker: _Worker) -> str:
        return "valid" if worker.secret is not None else "unsigned"

    def _on_episode(self, worker: _Worker, msg) -> None:
        if ros_contract.status_signature(msg, worker.secret, auth.SUMMARY) \
                != self._expected_signature(worker):
            self.counts["rejected_summaries"] += 1  # forged, or another run's
            return
        summary = ros_contract.parse_episode_status(msg)
        episode_id = str(summary.get("episode_id", ""))
        if worker.state == "running" and episode_id == worker.episode_id:
            self._complete(worker, summary)
        elif worker.state == "resetting":
            worker.summaries[episode_id] = summary

    def _on_status(self, worker: _Worker, msg) -> None:
        """Take a node's ready signal, ack or reject report from the worker's status topic."""
        values = ros_contract.parse_worker_status(msg)
        if not self._trusted(worker, msg, values):
            return
        role, instance = values["role"], str(values.get("instance", ""))
        worker.instances[role] = instance
        if role == "brain":
            self._count_brain_rejects(worker, instance, values)
        elif self._progressed(worker, values):
            worker.deadline = time.monotonic() + self._episode_timeout()
        want_role, counter = worker.awaiting
        if role != want_role or not counter or int(values.get("applied", 0)) < counter:
            return
        worker.awaiting = ("", 0)
        if worker.state == "configuring":
            worker.state = "idle"
        elif worker.state == "loading":
            self._reset(worker)

    @staticmethod
    def _progressed(worker: _Worker, values: dict) -> bool:
        """Note a running episode's progress from its sim's status (True: it moved on)."""
        step = ros_contract.progress_step(values, worker.episode_id, worker.progress_step)
        if worker.state != "running" or step is None:
            return False
        worker.progress_step = step
        return True

    def _trusted(self, worker: _Worker, msg, values: dict) -> bool:
        signature = ros_contract.status_signature(msg, worker.secret, auth.STATUS)
        pid = values.get("pid")
        if worker.pair is not None:
            if pid in worker.pair.past_pids:
                return False  # a late message of an earlier start of this pair
            if pid in worker.pair.pids:
                return signature == self._expected_signature(worker)
            self._foreign(worker, values, signature)
            return False
        if signature == self._expected_signature(worker):
            return True
        self.counts["rejected_status"] += 1
        self._say_once(worker, signature, f"[evolve] ignoring {values['role']} status in "
                       f"{worker.namespace}: " + (
                           "it is not authenticated (start it with -p secret_file:=<the file "
                           "this run uses>)" if signature == "unsigned" else
                           "its MAC does not match this run's secret file"
                           if signature == "invalid" else
                           "it is authenticated but this run has no secret file "
                           "(graph.secret_file)"))
        return False

    def _crowded(self, worker: _Worker) -> bool:
        """Refuse a first start whose namespace has more status writers than its two nodes.

        The other nodes' status usually says so first (``_foreign``); this catches
        the case where it has not arrived yet (discovered, not yet delivered).
        """
        if worker.pair is None or worker.generation != 1:
            return False
        writers = self.node.count_publishers(f"{worker.namespace.rstrip('/')}/"
                                             f"{ros_contract.topic('status')[1]}")
        if writers <= 2:
            return False
        self._fatal = (f"namespace {worker.namespace} already holds {writers - 2} other "
                       "node(s) publishing worker status: another run or a hand-started "
                       "worker on this ROS domain; give each run namespaces of its own (a "
                       "run id: workers.run_namespaces) or stop the other one")
        return True

    def _foreign(self, worker: _Worker, values: dict, signature: str) -> None:
        """Refuse (first start) or ignore a node in a spawned pair's namespace not started here."""
        self.counts["rejected_status"] += 1
        what = (f"{values['role']} node of another process (pid {values.get('pid')}, "
                f"{'another secret' if signature == 'invalid' else 'no valid MAC'})")
        if worker.generation == 1 and worker.state in ("starting", "configuring"):
            self._fatal = (f"namespace {worker.namespace} already holds a {what}: another run "
                           "or a hand-started worker on this ROS domain; give each run "
                           "namespaces of its own (a run id: workers.run_namespaces) or stop "
                           "the other one")
            return
        self._say_once(worker, "foreign", f"[evolve] ignoring a {what} in {worker.namespace}")

    def _say_once(self, worker: _Worker, key: str, text: str) -> None:
        if key not in worker.told:
            worker.told.add(key)
            self.log(text)

    def _count_brain_rejects(self, worker: _Worker, instance: str, values: dict) -> None:
        totals = {k[len("rejected."):]: int(v) for k, v in values.items()
                  if k.startswith("rejected.")}
        before = worker.brain_rejects.get(instance, {})
        for reason, total in totals.items():
            self.counts[f"brain_{reason}"] += total - before.get(reason, 0)
        worker.brain_rejects[instance] = totals

    # ------------------------------------------------------------------ outcomes

    def _complete(self, worker: _Worker, summary: dict) -> None:
        info = {k: v for k, v in summary.items() if k != "episode_id"}
        # Summed per generation into the stats row's "counters" (Population.stats_row).
        info["counters"] = {key: int(summary.get(key, 0)) for key in SUMMARY_REJECT_COUNTS}
        for key in SUMMARY_REJECT_COUNTS:
            self.counts[key] += int(summary.get(key, 0))
        self._finish(worker, result_from_summary(summary, self.config, info))

    def _finish(self, worker: _Worker, result: EvalResult) -> None:
        self._results[worker.job] = result
        worker.failures_in_a_row = 0
        worker.state, worker.job, worker.episode_id = "idle", None, ""
        worker.summaries.clear()

    def _fail(self, worker: _Worker, why: str) -> None:
        if worker.job is not None:
            self._queue.appendleft(worker.job)
        worker.job = None
        worker.summaries.clear()
        worker.failures_in_a_row += 1
        if worker.failures_in_a_row > MAX_FAILURES_IN_A_ROW:
            where = (f" (logs: {worker.pair.log_dir})" if worker.pair and worker.pair.log_dir
                     else "")
            raise WorkerFailure(f"worker {worker.namespace} failed "
                                f"{worker.failures_in_a_row} times "
                                f"in a row, last: {why}{where}")
        if worker.pair is None:
            # Its processes are not ours to restart: renew what is ours, the readers
            # (an episode whose summary never came may be a deaf reader's, not theirs).
            self._subscribe(worker)
            self.log(f"[evolve] external worker {worker.namespace} {why}; its genome goes "
                     "back to the queue, waiting for the worker's ready signal (readers "
                     "renewed)")
            self._begin_start(worker, launch=False)
            return
        self.restarts += 1
        self.log(f"[evolve] worker {worker.namespace} {why}; restarting it "
                 f"(restart #{self.restarts}), its genome goes back to the queue")
        self._begin_start(worker, launch=True)

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.executor.shutdown()


def discover_worker_namespaces(node, timeout_s: float,
                               wanted: list[str] | None = None) -> list[str]:
    """Namespaces that hold both a `sim` and a `brain` node (external workers)."""
    deadline = time.monotonic() + timeout_s
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    found: list[str] = []
    try:
        while time.monotonic() < deadline:
            interrupts.check()
            executor.spin_once(timeout_sec=0.1)
            names = node.get_node_names_and_namespaces()
            sims = {ns for name, ns in names if name == "sim"}
            brains = {ns for name, ns in names if name == "brain"}
            found = sorted(sims & brains)
            if wanted:
                if all(ns in found for ns in wanted):
                    return list(wanted)
            elif found:
                time.sleep(1.0)  # let the rest of the pairs appear too
                names = node.get_node_names_and_namespaces()
                found = sorted({ns for n, ns in names if n == "sim"}
                               & {ns for n, ns in names if n == "brain"})
                return found
    finally:
        executor.remove_node(node)
        executor.shutdown()
    return found if not wanted else [ns for ns in wanted if ns in found]
