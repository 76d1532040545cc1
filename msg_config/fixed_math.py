"""Arithmetic that gives the same bits on every CPU: an exponential of basic operations.

numpy's ``np.exp`` and glibc's ``exp`` pick their kernels by CPU feature (AVX-512,
AVX2, FMA), and their last bits differ between kernels; a simulation that calls
them is bit-reproducible only on the same kind of CPU.  :func:`fixed_exp` (one
float, CPython arithmetic) is built from table lookups and IEEE-exact basic
operations only, so it gives the same bits everywhere.  Used by the networks
(neat_brain.network: every sigmoid, also compiled from :func:`exp_lines`) and the
muscles (biped_sim.muscles: activation rates, passive torques).  Details and error
bounds: docs/neat.md, "Phenotype arithmetic".
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

# ------------------------------------------------------------------ fixed exp
#
# exp(z) = 2**(k / N) * exp(r), k = round(z N / ln 2), |r| <= ln2 / (2N) (+ tiny)
#        = 2**(k >> 8) * T[k & 255] * (1 + r q(r)),  N = 256,
# T[j] = 2**(j / N) correctly rounded, q(r) = 1 + r/2 + r^2/6 + r^3/24 (Taylor, so
# the truncation error is below r^5/120 < 4e-17 relative), r = z - k C_HI - k C_LO
# (Cody-Waite: C_HI holds the top 32 bits of ln2/N, so k C_HI is exact for |k| < 2^21
# and z - k C_HI is exact by Sterbenz's lemma).  The argument is clipped to
# [-EXP_LIMIT, EXP_LIMIT], inside which 2**(k >> 8) stays normal: no overflow,
# no subnormal rounding.  Error: the table's rounding (<= 0.5 ulp of T, up to 1 ulp of
# a result just below a power of two) plus the last addition's (0.5 ulp): <= 1.5 ulp
# of the exact value (measured 1.27 at worst); test/test_phenotype_determinism.py
# checks <= 1.5 ulp against 50-digit values and <= 2 ulp against math.exp.

EXP_LIMIT = 700.0
_BITS = 8
_N = 1 << _BITS
_BIAS = 1024                      # 2**k is _POW2[k + _BIAS]
_MAGIC = 6755399441055744.0       # 1.5 * 2**52: (t + M) - M rounds |t| < 2**51 to an int


def _decimal_constants() -> tuple[tuple[float, ...], float, float, float]:
    """T[j] = 2**(j/N) correctly rounded, N/ln2, and the split ln2/N = C_HI + C_LO.

    Computed with :mod:`decimal` (integer arithmetic, the same on every
    platform) at 40 digits, then rounded once to float.
    """
    with localcontext() as ctx:
        ctx.prec = 40
        ln2 = Decimal(2).ln()
        coarse = [(Decimal(a * 16) / _N * ln2).exp() for a in range(16)]
        fine = [(Decimal(b) / _N * ln2).exp() for b in range(16)]
        table = tuple(float(coarse[j >> 4] * fine[j & 15]) for j in range(_N))
        step = ln2 / _N
        hi = math.ldexp(float(int(step * (1 << 40))), -40)   # 32 significant bits
        lo = float(step - Decimal(hi))
        return table, float(_N / ln2), hi, lo


_TABLE, _INV_STEP, _STEP_HI, _STEP_LO = _decimal_constants()
_POW2 = tuple(math.ldexp(1.0, k - _BIAS) for k in range(2 * _BIAS))
_C3 = 1.0 / 6.0
_C4 = 1.0 / 24.0


def exp_lines(z: str, out: str) -> list[str]:
    """Source lines computing ``out = exp(z)`` (z a float local, already clipped).

    The single definition of the arithmetic: :func:`fixed_exp`, the networks'
    sigmoid and every compiled network step (neat_brain.network) are built from
    these lines.
    """
    return [
        f"kf = ({z} * {_INV_STEP!r} + {_MAGIC!r}) - {_MAGIC!r}",
        f"r = ({z} - kf * {_STEP_HI!r}) - kf * {_STEP_LO!r}",
        f"k = _floor(kf + {float(_BIAS * _N)!r})",
        f"t = _T[k & {_N - 1}]",
        f"{out} = (t + t * (r * (1.0 + r * (0.5 + r * ({_C3!r} + r * {_C4!r}))))) "
        f"* _P[k >> {_BITS}]",
    ]


def clip_lines(z: str) -> list[str]:
    """Source lines clipping ``z`` to [-EXP_LIMIT, EXP_LIMIT] (NaN passes through)."""
    return [f"if {z} > {EXP_LIMIT!r}:", f"    {z} = {EXP_LIMIT!r}",
            f"elif {z} < {-EXP_LIMIT!r}:", f"    {z} = {-EXP_LIMIT!r}"]


def generated_namespace() -> dict:
    """Globals that source built from :func:`exp_lines` needs: the tables, math.floor."""
    return {"_T": _TABLE, "_P": _POW2, "_floor": math.floor}


def _scalar_kernel():
    body = ["if z != z:", "    return z", *clip_lines("z"), *exp_lines("z", "e"), "return e"]
    namespace = generated_namespace()
    source = "\n".join(["def _exp(z):", *("    " + line for line in body)]) + "\n"
    exec(compile(source, "<msg_config.fixed_math:exp>", "exec"), namespace)  # noqa: S102
    return namespace["_exp"]


_exp_kernel = _scalar_kernel()


def fixed_exp(x: float) -> float:
    """exp(x) from basic IEEE operations only, the same bits on every platform.

    ``x`` is clipped to [-EXP_LIMIT, EXP_LIMIT] (so the result is always a
    normal float; exp(-700) ~ 9.9e-305, exp(700) ~ 1.0e304); NaN gives NaN.
    Error: at most 1.5 ulp of the exact value inside that range (2 ulp of
    ``math.exp``); see docs/neat.md, "Phenotype arithmetic".
    """
    return _exp_kernel(float(x))
