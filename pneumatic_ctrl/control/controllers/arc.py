"""ARC: adaptive robust control on the FL structure (derivation in ``docs/arc.rst``).

The plant's jerk, with the moving mass ``M``, the valve's flow a factor ``q`` of
the model's, the LuGre forces (sigma0, sigma1, F_C, F_S) a factor ``f_F`` and the
viscous sigma2 a factor ``f_v`` of the model's, is linear in five parameters once
it is divided by ``q`` (the model's values carry the subscript n)::

    (A1 / M_n) u^ = th1 j + th2 psi2 + th3 psi3 + th4 psi4 + th5

    th1 = (M / M_n) / q,  th2 = f_F / q,  th3 = f_v / q,  th4 = 1 / q,  th5 = d
    psi2 = dF_LuGre/dt / M_n,  psi3 = sigma2_n a / M_n,  psi4 = -(A1 h + load rate) / M_n

(``u^`` the valve term of the model for the voltage sent, ``h`` Eq. 7's state
term, ``d`` [m/s^3] a lumped constant disturbance). With the FL error polynomial
split as ``(s^2 + c1 s + c0)(s + k_s)`` and the sliding variable
``s = e'' + c1 e' + c0 e``, the law asks for::

    w = th1^ w_r + th2^ psi2 + th3^ psi3 + th4^ psi4 + th5^ - k_s s - K sat(s / phi)
    w_r = jd - c1 e'' - c0 e'

and the estimates follow the gradient ``dth^/dt = -gamma psi s`` (``psi1 = w_r``,
``psi5 = 1``), discontinuously projected onto the bounds the specification
declares. With the nominal estimates ``(1, 1, 1, 1, 0)`` and no robust term it is
FL-DF's law with FL-DF's gains. The robust gain ``K`` covers the largest error
the projection allows, so that ``|s|`` reaches the layer ``phi`` whatever the
estimates are doing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.layout import Signal
from pneumatic_ctrl.control.controllers.fl_law import (in_stroke, observer_bound,
                                                     valve_voltage)
from pneumatic_ctrl.control.controllers.spec import (ControllerSpec, Estimate, Gain, check_spec,
                                                     moving_mass, spec_field, valve_flow_ratio)
from pneumatic_ctrl.plant.cylinder import h_term
from pneumatic_ctrl.plant.friction import (continuous_rates_from, continuous_terms,
                                           friction_force, friction_rate)
from pneumatic_ctrl.plant.paper import PAPER_DESIGN_SPEC

__all__ = ["CONTROLLER", "ARCSpec", "law", "design_arc", "regressor_scales", "PARAMETERS"]

#: The adapted parameters, in the order of the controller's states after ``z_hat``.
PARAMETERS = ("th_M", "th_F", "th_v", "th_q", "th_d")


@dataclass(frozen=True)
class ARCSpec:
    """The FL error dynamics, the bounds the estimates are projected onto, and the adaptation."""

    settling_time: float = spec_field(
        PAPER_DESIGN_SPEC["settling_time"], "s", "2 % settling time of the dominant pair",
        "printed: Sec. 5 (FL's, so that ARC with its nominal estimates is FL-DF)")
    overshoot: float = spec_field(
        PAPER_DESIGN_SPEC["overshoot"], "1", "step overshoot of the dominant pair",
        "printed: Sec. 5", rule="fraction")
    third_pole_factor: float = spec_field(
        PAPER_DESIGN_SPEC["third_pole_factor"], "1", "k_s / real part of the pair",
        "printed: Sec. 5", rule="at_least_one")
    mass_uncertainty: float = spec_field(
        0.4, "1", "plant mass within M (1 +/- this)",
        "assumed: +/-40 %, a payload of the order of the moving mass (wider than the "
        "Monte Carlo's +/-30 %, so that its draws lie inside)", "nonnegative_fraction")
    valve_uncertainty: float = spec_field(
        0.3, "1", "valve flow within (1 +/- this) x the model's rating",
        "assumed: +/-30 %, a catalogue rating against a valve on a bench (wider than the "
        "Monte Carlo's +/-20 %)", "nonnegative_fraction")
    friction_low: float = spec_field(
        0.3, "1", "least factor of the plant's friction over the model's",
        "assumed: x0.3, below the Monte Carlo's x0.5")
    friction_high: float = spec_field(
        3.0, "1", "largest factor of the plant's friction over the model's",
        "assumed: x3, above the Monte Carlo's x2 (seals vary that much with wear, "
        "lubrication and temperature)")
    disturbance_bound: float = spec_field(
        2.0, "m/s^3", "|d|: the lumped constant jerk disturbance",
        "assumed: about the jerk of the paper's sine (0.45 m x (2 rad/s)^3 = 3.6 m/s^3), "
        "halved: a valve offset or a leak of that order")
    adaptation_time: float = spec_field(
        3.0, "s", "time constant of the estimates under the excitation scales below",
        "chosen: the grid of benchmarks/arc_tuning.py (1, 3, 10 s; docs/arc.rst)")
    excitation_speed: float = spec_field(
        0.5, "m/s", "speed scale of the motion the estimates learn from",
        "assumed: about the rms speed of the paper's sine (0.9 m/s peak)")
    excitation_jerk: float = spec_field(
        2.5, "m/s^3", "jerk scale of the motion the estimates learn from",
        "assumed: the rms jerk of the paper's sine, 3.6 m/s^3 / sqrt(2)")
    robust_fraction: float = spec_field(
        0.3, "1", "kappa: the robust gain's fraction of the largest |th~' psi| the bounds allow",
        "chosen: the grid of benchmarks/arc_tuning.py (0.3, 0.6, 0.9; docs/arc.rst); 1 covers "
        "the whole box", "unit_interval")
    adaptation_band: float = spec_field(
        1.0, "m/s^2", "s_a: the estimates learn from s clipped to +/- this",
        "assumed: the robust term's layer phi")
    reaching_margin: float = spec_field(
        50.0, "m/s^3", "eta: the robust gain's least value",
        "assumed: SMC's (eta / phi = 50 rad/s, about the FL third pole)")
    boundary_layer: float = spec_field(
        1.0, "m/s^2", "phi: half-width of the robust term's boundary layer in s",
        "assumed: SMC's")

    layer_rate: float = spec_field(
        50.0, "1/s", "largest gain K / layer on s inside the robust term's layer (the layer "
        "widens to K / layer_rate where K is large)",
        "chosen: the grid of benchmarks/arc_tuning.py (50, 60, 75 1/s, about the FL third "
        "pole of 53 rad/s; docs/arc.rst)")

    def __post_init__(self):
        check_spec(self)
        if not self.friction_low < 1.0 < self.friction_high:
            raise ValueError(f"ARCSpec.friction_low = {self.friction_low!r}, friction_high = "
                             f"{self.friction_high!r}: the model's friction (x1) must lie "
                             "between them")


@jit
def _project(rate, value, low, high):
    """Discontinuous projection: no rate that takes ``value`` beyond ``[low, high]``."""
    if value >= high and rate > 0.0:
        return 0.0
    if value <= low and rate < 0.0:
        return 0.0
    return rate


@jit
def _regressors(y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """``(s, w_r, psi3, psi4)`` at the measured values and ``(psi1, psi3, psi4)`` at the
    reference's (the adaptation's, see docs/arc.rst)."""
    c0, c1 = gains[0], gains[1]
    e0 = y - yd
    e1 = v - vd
    e2 = a - ad
    s = e2 + c1 * e1 + c0 * e0
    w_r = jd - c1 * e2 - c0 * e1
    psi3 = c.sigma2 * a / c.M
    psi4 = -(c.A1 * h_term(in_stroke(y, c), v, p1, p2, c) + load_rate) / c.M
    psi3_d = c.sigma2 * ad / c.M
    psi4_d = -(c.A1 * h_term(in_stroke(yd, c), vd, p1, p2, c) + load_rate) / c.M
    return s, w_r, psi3, psi4, jd, psi3_d, psi4_d


@jit
def _rates(xc, v, a, s, psi1, psi3, psi4, terms, gains, c):
    """``(dz^/dt, dth^/dt...)`` and ``(F^, psi2)`` at the states ``xc``; ``psi1, psi3,
    psi4`` the adaptation's regressors, ``terms`` Eq. 12's at ``v``."""
    z_dot, z_ddot = continuous_rates_from(v, a, xc[0], terms, c)
    psi2 = friction_rate(z_dot, z_ddot, c) / c.M
    g = gains
    # the estimates learn from s within the band only: beyond it the robust term is
    # what brings s back, and a start far from the reference would teach them its transient
    band = g[21]
    s_learn = s
    if s_learn > band:
        s_learn = band
    elif s_learn < -band:
        s_learn = -band
    return ((z_dot,
             _project(-g[3] * psi1 * s_learn, xc[1], g[8], g[13]),
             _project(-g[4] * psi2 * s_learn, xc[2], g[9], g[14]),
             _project(-g[5] * psi3 * s_learn, xc[3], g[10], g[15]),
             _project(-g[6] * psi4 * s_learn, xc[4], g[11], g[16]),
             _project(-g[7] * s_learn, xc[5], g[12], g[17])),
            friction_force(xc[0], z_dot, c), psi2)


@jit
def robust_gain(psi1, psi2, psi3, psi4, gains):
    """``K`` [m/s^3]: the fraction ``kappa`` of the largest ``|th~' psi|`` the bounds allow, plus
    the reaching margin ``eta``."""
    g = gains
    bound = ((g[13] - g[8]) * abs(psi1) + (g[14] - g[9]) * abs(psi2)
             + (g[15] - g[10]) * abs(psi3) + (g[16] - g[11]) * abs(psi4) + (g[17] - g[12]))
    return g[18] * bound + g[20]


@jit
def law(xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """The ARC law; states ``xc = (z_hat, th_M, th_F, th_v, th_q, th_d)``."""
    s, w_r, psi3, psi4, psi1_d, psi3_d, psi4_d = _regressors(y, v, a, p1, p2, yd, vd, ad, jd,
                                                             load_rate, gains, c)
    dxc, F_hat, psi2 = _rates(xc, v, a, s, psi1_d, psi3_d, psi4_d, continuous_terms(v, c),
                              gains, c)
    k_s = gains[2]
    K = robust_gain(w_r, psi2, psi3, psi4, gains)
    # the layer widens with K so that inside it the gain on s, K / layer, stays at most the
    # layer rate: the sampled loop does not bear the thousands per second K reaches at the
    # reversals on a plant lighter than the model (docs/arc.rst)
    layer = K / gains[22]
    if layer < gains[19]:
        layer = gains[19]
    ratio = s / layer
    if ratio > 1.0:
        ratio = 1.0
    elif ratio < -1.0:
        ratio = -1.0
    w = (xc[1] * w_r + xc[2] * psi2 + xc[3] * psi3 + xc[4] * psi4 + xc[5]
         - k_s * s - K * ratio)
    u, saturated = valve_voltage(c.M / c.A1 * w, y, p1, p2, c)
    q_hat = 1.0 / xc[4]
    return u, saturated, dxc, (F_hat, s, K, c.M * xc[1] * q_hat, q_hat)


@jit
def rate_terms(y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """What the rates need from a sample: the regressors and Eq. 12's terms at ``v``."""
    s, w_r, psi3, psi4, psi1_d, psi3_d, psi4_d = _regressors(y, v, a, p1, p2, yd, vd, ad, jd,
                                                             load_rate, gains, c)
    return v, a, s, psi1_d, psi3_d, psi4_d, continuous_terms(v, c), gains


@jit
def rates(xc, terms, c):
    """The law's ``dxc`` from :func:`rate_terms`, to the bit."""
    v, a, s, psi1, psi3, psi4, friction_terms, gains = terms
    return _rates(xc, v, a, s, psi1, psi3, psi4, friction_terms, gains, c)[0]


@jit
def _clip(value, low, high):
    """``value`` within ``[low, high]``."""
    if value > high:
        return high
    if value < low:
        return low
    return value


@jit
def bound(xc, gains, c):
    """``z^`` within LuGre's bound, each estimate within its projection bounds exactly.

    The discontinuous projection stops a rate that leaves the box, but a step of
    RK4 that starts inside can end a little outside; this puts it back on the
    bound (applied after every substep of the sampled controller).
    """
    g = gains
    return (observer_bound((xc[0],), c)[0], _clip(xc[1], g[8], g[13]),
            _clip(xc[2], g[9], g[14]), _clip(xc[3], g[10], g[15]),
            _clip(xc[4], g[11], g[16]), _clip(xc[5], g[12], g[17]))


def design_arc(bench, spec: ARCSpec, gain_set: str, y=None) -> tuple:
    """The gains: surface, k_s, adaptation rates, bounds, robust gain and layer."""
    from pneumatic_ctrl.control.design import fl_gains
    from pneumatic_ctrl.plant.equilibrium import rest_pressures
    g = fl_gains(spec.settling_time, spec.overshoot, spec.third_pole_factor)
    k_s = spec.third_pole_factor * 4.0 / spec.settling_time
    c1 = g.k3 - k_s
    c0 = g.k1 / k_s
    dM, dq = spec.mass_uncertainty, spec.valve_uncertainty
    q_lo, q_hi = 1.0 - dq, 1.0 + dq
    low = ((1.0 - dM) / q_hi, spec.friction_low / q_hi, spec.friction_low / q_hi, 1.0 / q_hi,
           -spec.disturbance_bound)
    high = ((1.0 + dM) / q_lo, spec.friction_high / q_lo, spec.friction_high / q_lo, 1.0 / q_lo,
            spec.disturbance_bound)
    # the regressors' scales on this bench under the declared excitation (docs/arc.rst)
    scale = regressor_scales(bench, spec, y)
    gamma = tuple(k_s / (spec.adaptation_time * x * x) for x in scale)
    return (c0, c1, k_s, *gamma, *low, *high, spec.robust_fraction, spec.boundary_layer,
            spec.reaching_margin, spec.adaptation_band, spec.layer_rate)


def regressor_scales(bench, spec: ARCSpec, y=None) -> tuple:
    """``|psi_i|`` [m/s^3] under the excitation speed and jerk, at rest pressures at ``y``.

    The motion is taken as a sine of speed amplitude ``V = excitation_speed`` and
    jerk amplitude ``J = excitation_jerk``, so of frequency ``omega = sqrt(J / V)``:
    ``psi1 ~ J``; the LuGre force swings by ``2 F_C`` at each reversal, its rate
    ``~ 2 F_C omega / M``; the viscous rate ``sigma2 V omega / M``; the
    compression term ``A1 |h| / M`` at the speed ``V``; ``psi5 = 1``.
    """
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack
    c = pack(bench)
    op = operating_point(bench, y)
    v = spec.excitation_speed
    omega = (spec.excitation_jerk / v) ** 0.5
    return (spec.excitation_jerk, 2.0 * c.F_C * omega / c.M, c.sigma2 * v * omega / c.M,
            abs(c.A1 * h_term(op.y, v, op.p1, op.p2, c)) / c.M, 1.0)


def arc_poles(bench, spec, gains, y=None) -> np.ndarray:
    """The error dynamics with the estimates at the truth: ``(s^2 + c1 s + c0)(s + k_s)``."""
    c0, c1, k_s = gains[0], gains[1], gains[2]
    return np.roots(np.polymul([1.0, c1, c0], [1.0, k_s]))


_ATOL = 1e-6
#: Each estimate's unit and its adaptation rate's (``dth/dt = -gamma psi s``).
_UNITS = {"th_M": ("1", "s^3/m^2"), "th_F": ("1", "s^3/m^2"), "th_v": ("1", "s^3/m^2"),
          "th_q": ("1", "s^3/m^2"), "th_d": ("m/s^3", "1/s^2")}
CONTROLLER = ControllerSpec(
    name="arc",
    label="ARC",
    description="adaptive robust control on the FL structure: mass, valve, friction and a "
                "disturbance estimated online with projection",
    gains=(Gain("c0", "1/s^2", "error gain of the surface s = e'' + c1 e' + c0 e"),
           Gain("c1", "1/s", "error-rate gain of the surface"),
           Gain("k_s", "1/s", "linear gain on s (the FL third pole)"),
           *(Gain(f"gamma_{p[3:]}", _UNITS[p][1], f"adaptation rate of {p}")
             for p in PARAMETERS),
           *(Gain(f"{p}_min", _UNITS[p][0], f"lower projection bound of {p}", signed=True)
             for p in PARAMETERS),
           *(Gain(f"{p}_max", _UNITS[p][0], f"upper projection bound of {p}")
             for p in PARAMETERS),
           Gain("kappa", "1", "fraction of the bound on |th~' psi| in the robust gain"),
           Gain("phi", "m/s^2", "boundary layer of the robust term"),
           Gain("eta", "m/s^3", "reaching margin of the robust gain"),
           Gain("s_a", "m/s^2", "band of s the estimates learn from"),
           Gain("layer_rate", "1/s", "largest gain on s inside the layer, K / layer")),
    states=(Signal("z_hat", "m", "bristle deflection of the friction observer", 0.0, 1e-13),
            Signal("th_M", "1", "(M / M_model) / q estimate", 1.0, _ATOL),
            Signal("th_F", "1", "LuGre friction factor / q estimate", 1.0, _ATOL),
            Signal("th_v", "1", "viscous friction factor / q estimate", 1.0, _ATOL),
            Signal("th_q", "1", "1 / q estimate (q: valve flow over the model's)", 1.0, _ATOL),
            Signal("th_d", "m/s^3", "lumped jerk disturbance estimate", 0.0, _ATOL)),
    outputs=(Signal("F_hat", "N", "friction estimate of the observer (the model's scale)"),
             Signal("s", "m/s^2", "sliding variable e'' + c1 e' + c0 e"),
             Signal("K", "m/s^3", "robust gain"),
             Signal("M_hat", "kg", "moving-mass estimate"),
             Signal("q_hat", "1", "valve flow estimate over the model's rating")),
    estimates=(Estimate("M_hat", moving_mass, "the plant's moving mass (cylinder.M)"),
               Estimate("q_hat", valve_flow_ratio,
                        "the plant valve's flow rating over the model's (q_max, or C for "
                        "ISO 6358)")),
    law=law,
    rate_terms=rate_terms,
    rates=rates,
    bound_states=bound,
    design=design_arc,
    spec_type=ARCSpec,
    linear_poles=arc_poles,
    color="tab:red",
)
