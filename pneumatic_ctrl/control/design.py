"""Design: linear model (Eq. 33), FL and PVA gains by pole placement, Lyapunov bound (Eq. 31).

The linear model comes from :func:`control.linearize` of the plant block
itself, reduced to its minimal ``u -> y`` part; the gains come from the
specifications of Sec. 5, and nothing printed in the paper is used as an
input here except where a function says so (``PAPER_PVA_GAINS``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from pneumatic_ctrl.plant.cylinder import PLANT_STATE_NAMES, cylinder_block
from pneumatic_ctrl.plant.equilibrium import OperatingPoint, operating_point
from pneumatic_ctrl.plant.paper import PAPER_DESIGN_SPEC, PAPER_PVA_GAINS
from pneumatic_ctrl.plant.params import Bench

__all__ = [
    "OperatingPoint", "operating_point", "check_valve_opens", "linearize_plant",
    "minimal_realization",
    "LinearModel", "linear_model", "stroke_family",
    "fl_settling_time", "fl_spec_from_bench",
    "FLGains", "fl_gains", "PVAGains", "pva_gains", "paper_pva_gains", "pva_closed_loop_poles",
    "pva_sine_error_rms", "scheduled_positions", "gain_warnings", "sampling_warning",
    "MAX_POLE_TS",
    "LyapunovBound", "lyapunov_bound", "ControllerDesign", "controller_designs",
    "Design", "design",
]


def linearize_plant(bench: Bench, y: float | None = None, *, friction: str = "continuous",
                    op=None):
    """Linearize the plant block at the rest state that holds its load, in SI units.

    :func:`control.linearize` perturbs every state by the same absolute
    ``eps``. In SI that step is lost in the roundoff of a pressure of 5e5 Pa,
    and for the velocity it is far larger than ``1/kv``, where the continuous
    LuGre functions switch. So the block is linearized in scaled states (each
    perturbation small against its own state, ``v`` against ``1/kv``) and the
    result is transformed back: ``A = S As S^-1``, ``B = S Bs``, ``C = Cs S^-1``.

    Returns
    -------
    control.StateSpace
        States ``y, v, p1, p2, z`` (the air meter ``m_air`` feeds nothing back and
        is left out); input ``u``; the block's outputs.
    """
    op = operating_point(bench, y) if op is None else op     # op: the rest state at y, if known
    plant = cylinder_block(bench, friction=friction)
    fr = bench.friction
    scale = np.array([bench.cylinder.L, 1e-3 / fr.kv, op.ps, op.ps, fr.F_S / fr.sigma0, 1e-3])

    import control as ct
    scaled = ct.nlsys(
        lambda t, xs, u, params: plant.updfcn(t, scale * xs, u, params) / scale,
        lambda t, xs, u, params: plant.outfcn(t, scale * xs, u, params),
        states=plant.nstates, inputs=plant.input_labels, outputs=plant.output_labels,
        name="plant_scaled")
    lin = ct.linearize(scaled, op.x / scale, [op.u, 0.0])
    # the air meter feeds nothing back: its state is left out of the model; the input is u
    keep = [i for i, name in enumerate(PLANT_STATE_NAMES) if name != "m_air"]
    S, S_inv = np.diag(scale[keep]), np.diag(1.0 / scale[keep])
    A, B, C = lin.A[np.ix_(keep, keep)], lin.B[keep, :1], lin.C[:, keep]
    return ct.ss(S @ A @ S_inv, S @ B, C @ S_inv, lin.D[:, :1],
                 states=[PLANT_STATE_NAMES[i] for i in keep], inputs=["u"],
                 outputs=plant.output_labels, name="plant_linear")


def _krylov_basis(A, b, tol):
    """Orthonormal basis of span{b, Ab, A^2 b, ...} (Arnoldi, re-orthogonalised)."""
    n = A.shape[0]
    norm_b = np.linalg.norm(b)
    if norm_b == 0.0:
        return np.zeros((n, 0))
    Q = [b / norm_b]
    for _ in range(n - 1):
        w = A @ Q[-1]
        for _ in range(2):
            for q in Q:
                w = w - (q @ w) * q
        nw = np.linalg.norm(w)
        if nw <= tol * np.linalg.norm(A, 2):
            break
        Q.append(w / nw)
    return np.column_stack(Q)


def minimal_realization(sys, tol: float = 1e-9):
    """Minimal part of a single-input single-output :class:`control.StateSpace`.

    Keeps the controllable, then the observable, subspace (Kalman
    decomposition by Arnoldi on a balanced copy). Works without slycot, which
    :func:`control.minreal` needs for state-space systems.
    """
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError(f"minimal_realization takes SISO systems, got {sys.ninputs} inputs "
                         f"and {sys.noutputs} outputs")
    import scipy.linalg
    _, (scale, _) = scipy.linalg.matrix_balance(sys.A, permute=False, separate=True)
    A = np.diag(1.0 / scale) @ sys.A @ np.diag(scale)
    B = sys.B[:, 0] / scale
    C = sys.C[0, :] * scale
    Qc = _krylov_basis(A, B, tol)
    Ac, Bc, Cc = Qc.T @ A @ Qc, Qc.T @ B, C @ Qc
    Qo = _krylov_basis(Ac.T, Cc, tol)
    Ao, Bo, Co = Qo.T @ Ac @ Qo, Qo.T @ Bc, Cc @ Qo
    import control as ct
    return ct.ss(Ao, Bo[:, None], Co[None, :], sys.D, inputs=sys.input_labels,
                 outputs=sys.output_labels)


@dataclass(frozen=True)
class LinearModel:
    """Eq. 33, ``Y/U = b0 / (s (s^2 + a2 s + a1))``, at position ``y``.

    ``residual`` holds what the minimal transfer function has beyond that
    form (its constant denominator term and higher numerator terms, relative
    to ``a1`` and ``b0``): a sanity figure that should be near zero.
    """

    y: float
    b0: float
    a1: float
    a2: float
    residual: float
    tf: object = field(repr=False, compare=False)

    def as_dict(self):
        return {"b0": self.b0, "a1": self.a1, "a2": self.a2}


def check_valve_opens(valve) -> None:
    """Raise ValueError unless the valve has a flow gain at its rest voltage (Eq. 33 needs it).

    Each valve law says what that takes (``check_linear`` of its
    :class:`~pneumatic_ctrl.plant.valve_laws.spec.ValveLaw`): for Eq. 3, opening
    cubics that start at zero and rise; for ISO 6358, no dead zone.
    """
    from pneumatic_ctrl.plant.valve_laws import law_of
    law_of(valve).check_linear(valve)


def linear_model(bench: Bench, y: float | None = None) -> LinearModel:
    """The plant's minimal ``u -> y`` transfer function at rest at ``y`` (default ``L/2``).

    Examples
    --------
    >>> from pneumatic_ctrl import paper_bench
    >>> from pneumatic_ctrl.control.design import linear_model
    >>> m = linear_model(paper_bench())
    >>> round(m.b0, 1), round(m.a1, 1), round(m.a2, 2)
    (617.7, 325.5, 19.13)
    """
    op = operating_point(bench, y)
    check_valve_opens(bench.valve)
    lin = linearize_plant(bench, op.y, op=op)
    siso = lin[lin.output_labels.index("y"), 0]
    import control as ct
    red = minimal_realization(ct.ss(siso.A, siso.B, siso.C, siso.D, inputs=["u"], outputs=["y"]))
    tf = ct.tf(red)
    num = np.atleast_1d(np.squeeze(tf.num[0][0]))
    den = np.atleast_1d(np.squeeze(tf.den[0][0]))
    num, den = num / den[0], den / den[0]
    fits = den.size == 4 and _eq33_residual(num, den) < _EQ33_TOLERANCE
    if not fits and bench.valve.leaks():
        # a leak makes the common-mode pressure a slow stable mode, seen by y with a zero
        # next to it: cancel that pair, keep Eq. 33
        num, den, gap = _cancel_leak_pair(siso, lin.state_labels)
        tf = ct.tf(num, den, inputs=["u"], outputs=["y"])
    else:
        gap = 0.0
    if den.size != 4:
        raise ValueError(f"the minimal u -> y model at y = {op.y:.4g} m has order "
                         f"{den.size - 1}, not the 3 of Eq. 33")
    b0, a2, a1 = float(num[-1]), float(den[1]), float(den[2])
    residual = max(_eq33_residual(num, den), gap)
    return LinearModel(y=op.y, b0=b0, a1=a1, a2=a2, residual=residual, tf=tf)


#: Largest residual (relative) a transfer function may have beyond Eq. 33's form.
_EQ33_TOLERANCE = 1e-6
#: Largest gap between a leak's common-mode pole and the zero that cancels it, relative to
#: the natural frequency sqrt(a1) of what remains (their effect on the response above it).
_LEAK_PAIR_GAP = 0.05


def _eq33_residual(num, den):
    """What a monic ``num/den`` of order 3 has beyond ``b0 / (s (s^2 + a2 s + a1))``."""
    return max(abs(den[3]) / abs(den[2]), float(np.max(np.abs(num[:-1]), initial=0.0))
               / abs(num[-1]))


def _cancel_leak_pair(siso, labels):
    """Eq. 33 of a plant whose valve leaks: its ``u -> y`` poles and zeros, one pair cancelled.

    The states kept are ``y, v, p1, p2`` (the bristle state is not moved at rest, see
    ``docs/model.rst``). Returns ``num``, the monic ``den`` and the gap of the
    cancelled pole and zero relative to the natural frequency of the pair that remains.
    """
    import scipy.linalg
    import scipy.signal

    keep = [labels.index(name) for name in ("y", "v", "p1", "p2")]
    A = siso.A[np.ix_(keep, keep)]
    _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    A = np.diag(1.0 / scale) @ A @ np.diag(scale)
    B = siso.B[keep, :] / scale[:, None]
    C = siso.C[:, keep] * scale[None, :]
    num, den = scipy.signal.ss2tf(A, B, C, siso.D)
    num = num[0].copy()
    # leading coefficients at roundoff level: y is three integrations from u
    num[np.abs(num) < 1e-9 * np.max(np.abs(num))] = 0.0
    num = np.trim_zeros(num, "f")
    gain = num[0] / den[0]
    zeros, poles = list(np.roots(num)), list(np.roots(den))
    if len(zeros) != 1:
        raise ValueError(f"a leaking valve's u -> y model has {len(zeros)} zeros, not the one "
                         "its common-mode pressure brings")
    z = zeros[0]
    p = min(poles, key=lambda q: abs(q - z))
    poles.remove(p)
    den = np.real(np.poly(poles))
    # the integrator is exact: the remaining root nearest zero is roundoff
    den[-1] = 0.0
    # at and above the natural frequency of Eq. 33's pair, (s - z)/(s - p) differs from 1
    # by at most about |p - z| / wn: the pair's share of the response there
    gap = abs(p - z) / math.sqrt(abs(den[2]))
    if gap > _LEAK_PAIR_GAP:
        raise ValueError(f"the leak's pole {p.real:.4g} and zero {z.real:.4g} 1/s are "
                         f"{100 * gap:.1f} % of the natural frequency apart: Eq. 33's "
                         "third-order form does not hold")
    return np.array([float(np.real(gain))]), den, float(gap)


def stroke_family(bench: Bench, fractions=None):
    """Linear models over the stroke, at ``y = fraction * L`` (default 5 % to 95 %)."""
    if fractions is None:
        fractions = np.linspace(0.05, 0.95, 19)
    return [linear_model(bench, f * bench.cylinder.L) for f in fractions]


@dataclass(frozen=True)
class FLGains:
    """Gains of Eq. 23, ``s^3 + k3 s^2 + k2 s + k1`` the error polynomial of Eq. 29.

    ``zeta`` and ``wn`` [rad/s] describe the dominant pair, ``poles`` all three.
    """

    k1: float
    k2: float
    k3: float
    zeta: float
    wn: float
    poles: tuple

    @property
    def Am(self) -> np.ndarray:
        """Error-dynamics matrix of Eq. 30."""
        return np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-self.k1, -self.k2, -self.k3]])

    def as_dict(self):
        return {"k1": self.k1, "k2": self.k2, "k3": self.k3}


def fl_settling_time(bench: Bench, overshoot: float = PAPER_DESIGN_SPEC["overshoot"]) -> float:
    """The settling time [s] that puts the FL dominant pair at the air springs' frequency.

    ``wn = sqrt(a1)`` of Eq. 33 at mid-stroke (the plant's own natural frequency: the
    chambers' air springs on the moving mass) and ``ts = 4 / (zeta wn)``, ``zeta`` that of
    the ``overshoot``: a closed loop as fast as the oscillation FL cancels, so that the
    valve is asked for flows of the order the plant's own dynamics move, on a long soft
    axis and a short stiff one alike.

    Raises
    ------
    ValueError
        For a bench without Eq. 33 (a valve without a flow gain at rest).
    """
    if not (isinstance(overshoot, (int, float)) and 0.0 < overshoot < 1.0):
        raise ValueError(f"overshoot = {overshoot!r}: must lie in (0, 1) (a fraction: 0.02 "
                         "for 2 %)")
    a1 = linear_model(bench).a1
    lnos = math.log(overshoot)
    zeta = -lnos / math.sqrt(math.pi ** 2 + lnos ** 2)
    return 4.0 / (zeta * math.sqrt(a1))


def fl_spec_from_bench(bench: Bench, **fields):
    """The FL specification with its settling time derived from ``bench``
    (:func:`fl_settling_time`), the other fields given or at their defaults.

    Not the default yet: the default is the paper's printed 0.6 s, which the paper's
    cases and the figures pinned on it keep; ``docs/positioning.rst`` runs both.
    """
    from pneumatic_ctrl.control.controllers.spec import FLSpec
    overshoot = fields.get("overshoot", PAPER_DESIGN_SPEC["overshoot"])
    return FLSpec(**{"settling_time": fl_settling_time(bench, overshoot), **fields})


def fl_gains(settling_time: float = PAPER_DESIGN_SPEC["settling_time"],
             overshoot: float = PAPER_DESIGN_SPEC["overshoot"],
             third_pole_factor: float = PAPER_DESIGN_SPEC["third_pole_factor"]) -> FLGains:
    """FL gains from a 2nd-order specification plus a fast third pole (Sec. 5).

    Parameters
    ----------
    settling_time : float
        2 % settling time [s] of the dominant pair, ``4 / (zeta wn)``.
    overshoot : float
        Largest step overshoot of the dominant pair, as a fraction (0.02 = 2 %).
    third_pole_factor : float
        The real pole sits this many times farther left than ``zeta wn``.

    Examples
    --------
    >>> g = fl_gains()
    >>> round(g.k1, 1), round(g.k2, 2), round(g.k3, 2)
    (3899.0, 784.22, 66.67)
    """
    for name, value, ok, rule in (
            ("settling_time", settling_time, settling_time > 0, "must be positive"),
            ("overshoot", overshoot, 0 < overshoot < 1, "must lie in (0, 1)"),
            ("third_pole_factor", third_pole_factor, third_pole_factor > 0, "must be positive")):
        if not (math.isfinite(value) and ok):
            raise ValueError(f"{name} = {value!r}: {rule}")
    log_os = math.log(overshoot)
    zeta = -log_os / math.sqrt(math.pi**2 + log_os**2)
    sigma = 4.0 / settling_time
    wn = sigma / zeta
    wd = wn * math.sqrt(1.0 - zeta**2)
    poles = (complex(-sigma, wd), complex(-sigma, -wd), complex(-third_pole_factor * sigma, 0.0))
    coeffs = np.real(np.poly(poles))
    return FLGains(k1=float(coeffs[3]), k2=float(coeffs[2]), k3=float(coeffs[1]),
                   zeta=zeta, wn=wn, poles=poles)


@dataclass(frozen=True)
class PVAGains:
    """Gains of Eq. 32, ``u = -k_pos e - k_vel e' - k_acc e''`` [V/m, V s/m, V s^2/m].

    The paper calls them kp, kv and ka; here ``kv`` is only the LuGre sharpness.
    """

    k_pos: float
    k_vel: float
    k_acc: float
    label: str

    def as_dict(self):
        return {"k_pos": self.k_pos, "k_vel": self.k_vel, "k_acc": self.k_acc}


def _companion(model: LinearModel):
    """Eq. 33 in the states (y, y', y'')."""
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -model.a1, -model.a2]])
    B = np.array([[0.0], [0.0], [model.b0]])
    return A, B


def pva_gains(model: LinearModel, fl: FLGains) -> PVAGains:
    """PVA gains that give Eq. 33 the FL error polynomial (``control.place``)."""
    A, B = _companion(model)
    import control as ct
    K = ct.place(A, B, list(fl.poles))
    return PVAGains(k_pos=float(K[0, 0]), k_vel=float(K[0, 1]), k_acc=float(K[0, 2]),
                    label="rule: same characteristic polynomial as FL, on Eq. 33")


def paper_pva_gains() -> PVAGains:
    """The PVA gains printed in Sec. 5 (only the position gain follows the stated rule)."""
    kp, kv, ka = (PAPER_PVA_GAINS[k] for k in ("kp", "kv", "ka"))   # the paper's names
    return PVAGains(k_pos=kp, k_vel=kv, k_acc=ka, label="printed in Sec. 5")


def pva_closed_loop_poles(model: LinearModel, gains: PVAGains) -> np.ndarray:
    """Poles of Eq. 33 under Eq. 32."""
    A, B = _companion(model)
    K = np.array([[gains.k_pos, gains.k_vel, gains.k_acc]])
    return np.linalg.eigvals(A - B @ K)


def pva_sine_error_rms(model: LinearModel, gains: PVAGains, amplitude: float,
                       omega: float) -> float:
    """Steady RMS position error [m] of Eq. 33 under Eq. 32 tracking a sine.

    The error transfer function is ``E/Yd = -1 / (1 + G(s) C(s))`` with
    ``G`` the model's transfer function and ``C = k_pos + k_vel s + k_acc s^2``; its
    gain at ``j omega`` times ``amplitude / sqrt(2)``.
    """
    if not (math.isfinite(amplitude) and math.isfinite(omega) and omega > 0):
        raise ValueError(f"amplitude = {amplitude!r}, omega = {omega!r}: must be finite, "
                         "omega positive")
    s = 1j * omega
    G = complex(np.squeeze(model.tf(s)))
    C = gains.k_pos + gains.k_vel * s + gains.k_acc * s * s
    return float(abs(1.0 / (1.0 + G * C)) * abs(amplitude) / math.sqrt(2.0))


@dataclass(frozen=True)
class LyapunovBound:
    """Eq. 31: ``||x|| <= factor * Gamma`` with ``factor = 2 lambda_max(P) / lambda_min(Q)``."""

    P: np.ndarray = field(repr=False)
    Q: np.ndarray = field(repr=False)
    lambda_max_P: float
    lambda_min_Q: float
    factor: float

    def bound(self, gamma: float) -> float:
        """Radius of the error ball for a friction residual bounded by ``gamma`` [m/s^3]."""
        if not (math.isfinite(gamma) and gamma >= 0):
            raise ValueError(f"gamma = {gamma!r}: must be finite and >= 0")
        return self.factor * gamma

    def as_dict(self):
        return {"lambda_max_P": self.lambda_max_P, "lambda_min_Q": self.lambda_min_Q,
                "factor": self.factor}


def lyapunov_bound(fl: FLGains, Q=None) -> LyapunovBound:
    """Solve ``Am^T P + P Am = -Q`` (``Q = I`` by default) with :func:`control.lyap`."""
    Q = np.eye(3) if Q is None else np.asarray(Q, dtype=float)
    if Q.shape != (3, 3) or not np.allclose(Q, Q.T) or np.min(np.linalg.eigvalsh(Q)) <= 0:
        raise ValueError("Q must be a symmetric positive definite 3x3 matrix")
    # control.lyap(A, Q) solves A X + X A^T + Q = 0; pass Am^T for Am^T P + P Am.
    import control as ct
    P = ct.lyap(fl.Am.T, Q)
    lmax = float(np.max(np.linalg.eigvalsh(P)))
    lmin = float(np.min(np.linalg.eigvalsh(Q)))
    return LyapunovBound(P=P, Q=Q, lambda_max_P=lmax, lambda_min_Q=lmin, factor=2 * lmax / lmin)


@dataclass(frozen=True)
class ControllerDesign:
    """One registered controller's gains for one gain set, and the poles they place."""

    name: str
    gain_set: str
    gains: dict
    poles: tuple
    spec: object = field(repr=False)
    poles_with_filters: tuple = ()
    warnings: tuple = ()

    def as_dict(self):
        out = {"gains": self.gains, "poles": _pole_pairs(self.poles)}
        if self.poles_with_filters:
            out["poles_with_filters"] = _pole_pairs(self.poles_with_filters)
        out["warnings"] = list(self.warnings)
        return out


def _design_warnings(label, gain_set, gains, poles, filtered, at=""):
    """What a designer must hear about: negative gains, unstable poles (``at``: where)."""
    negative = [f"{k} = {v:.4g}" for k, v in gains.items() if v < 0]
    out = ([f"{label} ({gain_set}): negative gain{'s' if len(negative) > 1 else ''} "
            + ", ".join(negative)] if negative else [])
    for where, p in (("", poles), (" with the filters", filtered)):
        unstable = [z for z in p if z.real > 0]
        if unstable:
            out.append(f"{label} ({gain_set}): unstable loop{where}{at}, pole at "
                       f"{max(unstable, key=lambda z: z.real).real:+.4g} 1/s")
    return tuple(out)


def scheduled_positions(ctrl, gains) -> tuple:
    """The grid positions [m] a scheduled controller's gains name (``y_0``, ``y_1``, ...)."""
    return tuple(float(g) for name, g in zip(ctrl.gain_names, gains)
                 if name.startswith("y_") and name[2:].isdigit())


def gain_warnings(ctrl, bench: Bench, spec, gains, gain_set: str = "rule",
                  y: float | None = None) -> tuple:
    """What ``design`` warns about for ``gains`` of the controller ``ctrl`` on ``bench``.

    A negative gain; an unstable linear closed loop at ``y`` (default ``L/2``), without and
    with the filters, and for a scheduled controller also at each grid position its gains
    name. A bench without Eq. 33 (a valve with a dead zone) has no poles to check; its
    gains are still checked for sign.
    """
    named = {g.name: float(v) for g, v in zip(ctrl.gains, gains) if not g.signed}
    positions = scheduled_positions(ctrl, gains)
    out = list(_design_warnings(ctrl.label, gain_set, named, (), ()))
    for where in ((y,) + positions if positions else (y,)):
        try:
            poles = (tuple(ctrl.linear_poles(bench, spec, gains, where))
                     if ctrl.linear_poles is not None else ())
            filtered = (tuple(ctrl.filtered_poles(bench, spec, gains, where))
                        if ctrl.filtered_poles is not None else ())
        except ValueError:
            continue
        at = f" at y = {where:.4g} m" if where is not None and positions else ""
        out.extend(w for w in _design_warnings(ctrl.label, gain_set, {}, poles, filtered, at)
                   if w not in out)
    return tuple(out)


#: The largest ``|p| TS`` a sampled realisation of a design is accepted for: 0.5 rad, a
#: pole sampled about 12 times per period (assumed: the usual rule asks 10 to 30; at pi the
#: samples no longer tell the pole's oscillation apart).
MAX_POLE_TS = 0.5


def sampling_warning(ctrl, bench: Bench, spec, gains, ts: float) -> str:
    """Why a controller sampled every ``ts`` [s] cannot realise its design, or ``""``.

    The design's fastest linear pole ``|p|`` against :data:`MAX_POLE_TS`: the
    export refuses such a design, a sampled simulation warns of it (its
    controller states, integrated between samples, may still run away).
    """
    if ctrl.linear_poles is None:
        return ""
    spec = ctrl.spec_type() if spec is None else spec
    try:
        fastest = float(np.max(np.abs(ctrl.linear_poles(bench, spec, gains))))
    except ValueError:
        return ""
    if fastest * ts <= MAX_POLE_TS:
        return ""
    return (f"sample_time = {ts!r}: the {ctrl.label} design places a pole at "
            f"{fastest:.4g} rad/s, which a controller sampled every {ts:g} s cannot realise "
            f"(|p| TS = {fastest * ts:.3g} > {MAX_POLE_TS}); sample at "
            f"{MAX_POLE_TS / fastest:.3g} s or faster, or design slower poles "
            "(--settling-time, or the --spec field that places that pole)")


def _pole_pairs(p):
    return [[float(np.real(z)), float(np.imag(z))]
            for z in sorted(p, key=lambda z: (z.real, z.imag))]


def controller_designs(bench: Bench, y: float | None = None, specs=None, *,
                       skip_undesignable: bool = False, **common) -> tuple:
    """Every registered controller's gains for every gain set it has, designed for ``bench``.

    ``specs`` maps a controller name to its design specification; the others
    get their specification's defaults with the fields in ``common`` (for
    example ``settling_time=0.8``) replaced where they have them. With
    ``skip_undesignable``, a design that raises ValueError (PVA's rule on a
    valve with a dead zone, which has no Eq. 33) is kept as a design without
    gains and a warning saying why, instead of raising.
    """
    from pneumatic_ctrl.control.controllers import CONTROLLERS

    specs = {} if specs is None else dict(specs)
    unknown = sorted(set(specs) - set(CONTROLLERS))
    if unknown:
        raise ValueError(f"specs: unknown controllers {unknown}")
    out = []
    for name, ctrl in CONTROLLERS.items():
        spec = specs.get(name)
        if spec is None:
            fields = {f.name for f in dataclasses.fields(ctrl.spec_type)}
            spec = ctrl.spec_type(**{k: v for k, v in common.items() if k in fields})
        for gain_set in ctrl.gain_sets:
            try:
                gains = ctrl.design_gains(bench, spec, gain_set, y)
            except ValueError as exc:
                if not skip_undesignable:
                    raise
                # a design that needs Eq. 33 where the bench has none: said, not fatal
                out.append(ControllerDesign(
                    name=name, gain_set=gain_set, gains={}, poles=(), spec=spec,
                    warnings=(f"{ctrl.label} ({gain_set}): not designed: {exc}",)))
                continue
            try:
                poles = (tuple(ctrl.linear_poles(bench, spec, gains, y))
                         if ctrl.linear_poles is not None else ())
                filtered = (tuple(ctrl.filtered_poles(bench, spec, gains, y))
                            if ctrl.filtered_poles is not None else ())
                no_poles = ()
            except ValueError as exc:
                if not skip_undesignable:
                    raise
                poles, filtered = (), ()
                no_poles = (f"{ctrl.label} ({gain_set}): no poles: {exc}",)
            named = dict(zip(ctrl.gain_names, gains))
            unsigned = {g.name: named[g.name] for g in ctrl.gains if not g.signed}
            found = _design_warnings(ctrl.label, gain_set, unsigned, poles, filtered)
            # a scheduled controller: its loop at each grid position too
            found += tuple(w for w in gain_warnings(ctrl, bench, spec, gains, gain_set, y)
                           if w not in found) if scheduled_positions(ctrl, gains) else ()
            out.append(ControllerDesign(
                name=name, gain_set=gain_set, gains=named, poles=poles, spec=spec,
                poles_with_filters=filtered, warnings=found + no_poles))
    return tuple(out)


@dataclass(frozen=True)
class Design:
    """Everything ``pneumatic-ctrl design`` reports.

    ``model`` and ``pva_rule`` are None when the bench has no Eq. 33 (a valve
    with a dead zone, or a leak whose pole no zero cancels); ``model_error``
    then says why, and the designs that need no linear model are still made.
    """

    operating_point: OperatingPoint
    model: LinearModel | None
    fl: FLGains
    pva_rule: PVAGains | None
    pva_paper: PVAGains
    lyapunov: LyapunovBound
    controllers: tuple = ()
    model_error: str = ""

    def as_dict(self):
        op = self.operating_point
        controllers = {}
        for d in self.controllers:
            controllers.setdefault(d.name, {})[d.gain_set] = d.as_dict()
        model, rule = self.model, self.pva_rule
        return {
            "linear_model": model.as_dict() if model is not None else None,
            **({"linear_model_error": self.model_error} if model is None else {}),
            "fl_gains": self.fl.as_dict(),
            "pva_gains": {"rule": rule.as_dict() if rule is not None else None,
                          "paper": self.pva_paper.as_dict()},
            "closed_loop_poles": {
                "fl": _pole_pairs(np.linalg.eigvals(self.fl.Am)),
                "pva_rule": (_pole_pairs(pva_closed_loop_poles(model, rule))
                             if rule is not None else None),
                "pva_paper": (_pole_pairs(pva_closed_loop_poles(model, self.pva_paper))
                              if model is not None else None),
            },
            "controllers": controllers,
            "warnings": [w for d in self.controllers for w in d.warnings],
            "lyapunov": self.lyapunov.as_dict(),
            "operating_point": op.as_dict(),
        }


def design(bench: Bench, y: float | None = None, *, specs=None, **spec) -> Design:
    """Linear model, FL and PVA gains, every controller's gains and the Lyapunov factor.

    ``spec`` takes the keywords of :func:`fl_gains` (the FL error dynamics);
    ``specs`` maps a controller name to its own design specification (see
    :func:`controller_designs`).
    """
    op = operating_point(bench, y)
    fl = fl_gains(**spec)
    try:
        model, error = linear_model(bench, y), ""
    except ValueError as exc:
        model, error = None, str(exc)
    return Design(operating_point=op, model=model, fl=fl,
                  pva_rule=pva_gains(model, fl) if model is not None else None,
                  pva_paper=paper_pva_gains(), lyapunov=lyapunov_bound(fl),
                  controllers=controller_designs(bench, y, specs, skip_undesignable=True,
                                                 **spec),
                  model_error=error)
