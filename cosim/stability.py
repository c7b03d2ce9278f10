"""Stability of the sampled closed loop: the plant linearised at a grasp state, the controller held
over the communication step h (issue 7, item 4a).

Plant: the flattened DAE without the controller, x' = f(x, z, u), 0 = g(x, z, u), linearised at the
grasp's rest state (the end of the monolithic run; see `check` for why) with z eliminated (g is affine in z, see
fmu/plant.eliminate_algebraic): dx' = A dx + B du. Controller: the law's Jacobian K = du/dy at the same state,
y = C x the joint angles and velocities it reads. Over one step, exactly (matrix exponential):

    Phi = e^{A h},  Gamma = int_0^h e^{A s} ds B
    Gauss-Seidel (plant first; zero-order hold):  x_{k+1} = (Phi + Gamma K C) x_k
    Jacobi (the controller answers one step late): [x; u]_{k+1} = [[Phi, Gamma], [K C, 0]] [x; u]_k

The loop is stable while the spectral radius rho <= 1. Modes the continuous loop itself has near
rho = 1 (the object's free directions, the slow adaptation of eqs. 19-20, the 3-D object's quaternion
norm) are not sampling modes: rho is taken over the eigenvalues other than e^{lambda h} of the
continuous closed-loop eigenvalues with Re lambda >= -NEUTRAL max|lambda| at the linearisation state.
The mode that limits h is the one whose eigenvalue leaves the unit circle at the critical step
(found by its eigenvector), named by the joint velocity it moves most. Two kinds, for either
controller (eqs. 18-20, 52-56):
  - the damping term -c q' on one joint (a real pole lambda = -c / I_eff, I_eff the effective inertia
    the damping sees in the grasp): held over the step it gives c h / I_eff, stable while < 2 (ZOH) or
    < 1 (one-step delay). paper_2d: finger 1's distal joint, 1.315 / 0.657 ms.
  - an oscillation of the law's position feedback (a pole -s +- i omega, s << omega): the estimators'
    stiffness on the joints, in paper_3d / paper_3d_card the mass estimate of eq. (53), g^2/(4 gamma_M)
    on the tips' summed height (omega ~ 1490 rad/s, omega ~ gamma_M^-1/2). A held stiffness acts about
    h/2 late (ZOH; one-step delay 3h/2), i.e. adds the damping -omega^2 h/2 to the mode's own 2 s:
    unstable near omega^2 h/(4 s) = 1 (ZOH) or 1/3 (delay). paper_3d_card: 0.260 / 0.0856 ms, that
    estimate within 2 % (docs/cosim-3d.md). The report names the gain the frequency follows most
    (d ln omega / d ln gain, by a 1 % change of each of f_d, c, gamma).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from blindgrasp.components import GraspController
from blindgrasp.fmu import FmuExportError
from blindgrasp.fmu.plant import eliminate_algebraic
from blindgrasp.solver import Problem
from blindgrasp.solver.initialize import consistent_state

from .plant_slave import plant_system
from .slave import CosimError

ALGORITHMS = ("gauss-seidel", "jacobi")
NEUTRAL = 1e-6      # a continuous mode with Re lambda >= -NEUTRAL max|lambda| is the loop's own (sampling_eigs)


def expm(M: np.ndarray) -> np.ndarray:
    """e^M by scaling and squaring with the [6/6] Pade approximant (Higham 2005, Alg. 2.3)."""
    M = np.asarray(M, dtype=float)
    norm = np.linalg.norm(M, 1)
    s = max(0, int(np.ceil(np.log2(norm / 0.5))) if norm > 0.5 else 0)
    A = M / 2.0 ** s
    c = [1.0, 1 / 2, 5 / 44, 1 / 66, 1 / 792, 1 / 15840, 1 / 665280]
    eye = np.eye(len(A))
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (c[1] * eye + c[3] * A2 + c[5] * A4)
    V = c[0] * eye + c[2] * A2 + c[4] * A4 + c[6] * A6
    E = np.linalg.solve(V - U, V + U)
    for _ in range(s):
        E = E @ E
    return E


@dataclass
class Mode:
    """The mode of the sampled loop that limits the step."""

    eigenvalue: complex        # of the one-step map at the step asked
    finger: str                # e.g. "finger1"
    joint: int                 # 1-based
    state: str                 # the state its eigenvector moves most, e.g. "finger1.qd[3]"
    c: float                   # the law's damping gain of that joint (c_i, or c_q20 on a base joint) [N.m.s/rad]
    I_eff: float               # effective inertia of that joint in the grasp [kg.m2]
    pole: float                # real part of the continuous closed-loop eigenvalue [1/s]
    omega: float = 0.0         # its imaginary part [rad/s]: 0 for the damping term, > |pole| for an oscillation
    term: str = ""             # an oscillation: the law's gain its frequency follows most, e.g. "controller.gamma_M"
    sensitivity: float = 0.0   # d ln(omega) / d ln(that gain)

    @property
    def oscillatory(self) -> bool:
        """A lightly damped oscillation of the law's position feedback (the estimators' stiffness on the
        joints, eqs. 19-20 / 53-56), not the held damping term of one joint."""
        return self.omega > abs(self.pole)

    def chi(self, h: float) -> float:
        """c h / I_eff at step h."""
        return self.c * h / self.I_eff

    def held_ratio(self, h: float) -> float:
        """omega^2 h / (4 |pole|): a held stiffness acts about h/2 late, i.e. adds the damping -omega^2 h/2
        to the mode's own 2 |pole| (a zero-order hold: unstable above 1; a one-step delay, 3h/2 late: above 1/3)."""
        return self.omega ** 2 * h / (4 * abs(self.pole))


@dataclass
class StabilityReport:
    """Result of check(problem, h, algorithm)."""

    h: float
    algorithm: str
    spectral_radius: float
    critical_step: float      # largest stable step [s] (bisection on rho = 1)
    mode: Mode
    state: str                # where the plant was linearised

    @property
    def stable(self) -> bool:
        return self.h <= self.critical_step

    @property
    def limit(self) -> float:
        """c h / I_eff at which a single held damping term becomes unstable: 2 (ZOH) or 1 (delay)."""
        return 2.0 if self.algorithm == "gauss-seidel" else 1.0

    @property
    def message(self) -> str:
        m = self.mode
        verdict = "stable" if self.stable else "UNSTABLE"
        held = "zero-order hold" if self.algorithm == "gauss-seidel" else "one-step delay"
        head = (f"{self.algorithm} at h = {self.h:.4g} s: {verdict}, spectral radius {self.spectral_radius:.4f}; "
                f"critical step {self.critical_step:.4g} s. ")
        if m.oscillatory:
            return head + (f"Limiting mode: an oscillation of the law's position feedback at {m.omega:.4g} rad/s "
                           f"(continuous pole {m.pole:.4g} +- {m.omega:.4g}j 1/s), its frequency set by {m.term} "
                           f"(d ln omega / d ln {m.term.rsplit('.', 1)[-1]} = {m.sensitivity:.2f}), moving "
                           f"{m.finger} joint {m.joint} ({m.state}) most; omega^2 h/(4 |Re|) = "
                           f"{m.held_ratio(self.h):.3g} (a lone held stiffness is unstable above about "
                           f"{1.0 if self.algorithm == 'gauss-seidel' else 1 / 3:.3g} with a {held}). "
                           f"Linearised at {self.state}.")
        return head + (f"Limiting mode: {m.finger} joint {m.joint} "
                       f"({m.state}), the law's damping -c q' (c = {m.c:.3g} N.m.s/rad) on I_eff = {m.I_eff:.3g} kg.m2 "
                       f"(continuous pole {m.pole:.4g} 1/s), c h/I_eff = {m.chi(self.h):.3g} (a held damping term "
                       f"alone is unstable above {self.limit:g} with a {held}). Linearised at {self.state}.")

    def __str__(self):
        return self.message


class LoopModel:
    """The linearised plant and controller of a problem (built once; `radius(h, algorithm)` is cheap)."""

    def __init__(self, problem: Problem, at: str = "rest", monolithic=None):
        """at: "rest" (the end of the monolithic run: `monolithic`, a finished run of the problem,
        else run now) or "initial" (the consistent state of t = 0)."""
        full = problem.build()
        ctrls = [c for c in full.components.values() if isinstance(c, GraspController)]
        if len(ctrls) != 1:
            raise CosimError(f"{problem.source}: the stability check needs exactly one blind-grasp controller "
                             f"(BlindGraspController or BlindGraspController3D), found {len(ctrls)}")
        ctrl = self.controller = ctrls[0]
        system, input_param = plant_system(problem)
        flat = self.flat = system.flatten()
        x0, _, p = consistent_state(flat, np.array(flat.p_values, dtype=float), problem.initial)
        try:
            xdot, _ = eliminate_algebraic(flat, f"{problem.source}: stability check")
        except FmuExportError as err:
            raise CosimError(str(err)) from None
        u_idx = [flat.p_index(input_param[n]) for n in input_param]
        u_sym = ca.vertcat(*[flat.p[k] for k in u_idx])
        self._lin = ca.Function("lin", [flat.x, flat.p], [ca.jacobian(xdot, flat.x), ca.jacobian(xdot, u_sym)])
        self._p = p
        # controller: which plant states it reads (y = C x) and which plant inputs it drives
        from .closed_loop import controller_connections
        from .function_slave import FunctionSlave

        law = FunctionSlave.from_controller(ctrl)
        pairs = controller_connections(full, "plant", ctrl.name)
        x_of = {n: k for k, n in enumerate(flat.x_names)}
        in_names = list(input_param)
        C = np.zeros((len(law.inputs), flat.x.numel()))
        S = np.zeros((len(in_names), len(law.outputs)))    # plant inputs <- law outputs
        for a, b in pairs:
            sa, va = a.split(".", 1)
            sb, vb = b.split(".", 1)
            if sa == "plant":
                C[law.inputs.index(vb), x_of[va]] = 1.0
            else:
                S[in_names.index(vb), law.outputs.index(va)] = 1.0
        yk = ca.SX.sym("y", len(law.inputs))
        c0 = (C @ x0)[law._captured_from]                  # q_i(0), eqs. 19-20
        pk = ca.SX.sym("p", len(law.p))
        self._K_of_p = ca.Function("K", [yk, pk], [S @ ca.jacobian(law.fn(yk, pk, c0), yk)])
        self._law_p = np.asarray(law.p, dtype=float)
        self._gain_names = [q.name for q in ctrl.parameter_list()]
        self.law = ca.Function("u", [yk], [S @ law.fn(yk, law.p, c0)])   # plant inputs u(y), the law itself
        self.C, self.x0 = C, x0
        self.x_names, self.in_names = flat.x_names, in_names
        self.gains = _gains(ctrl)                          # finger<i>.qd[k] -> its damping gain
        if at == "initial":
            self.relinearise(x0, "the consistent initial state (t = 0)")
        elif at == "rest":
            x_rest, t_rest, why = _rest_state(problem, flat.x_names, monolithic)
            if x_rest is None:
                self.relinearise(x0, f"the consistent initial state (t = 0): no rest state, {why}")
            else:
                self.relinearise(x_rest, f"the rest state of the monolithic run (t = {t_rest:g} s)")
        else:
            raise CosimError(f"stability check: at={at!r}: expected 'rest' or 'initial'")

    def relinearise(self, x: np.ndarray, where: str = ""):
        """Linearise plant and law at the plant state x (the controller's q_i(0) stay those of t = 0)."""
        x = self.x_lin = np.asarray(x, dtype=float)
        A, B = (np.array(M) for M in self._lin(x, self._p))
        self.A, self.B, self.KC = A, B, np.array(self._K_of_p(self.C @ x, self._law_p)) @ self.C
        self.continuous = np.linalg.eigvals(A + B @ self.KC)
        self._critical = {}
        self.state = where or "a given state"

    def one_step(self, h: float, algorithm: str) -> np.ndarray:
        nx, nu = self.B.shape
        E = expm(np.block([[self.A, self.B], [np.zeros((nu, nx + nu))]]) * h)
        Phi, Gamma = E[:nx, :nx], E[:nx, nx:]
        if algorithm == "gauss-seidel":
            return Phi + Gamma @ self.KC
        return np.block([[Phi, Gamma], [self.KC, np.zeros((nu, nu))]])

    def sampling_eigs(self, h: float, algorithm: str):
        """(eigenvalues, eigenvectors) of the one-step map, less those of modes the continuous loop
        itself does not damp (Re lambda >= 0 at this state: e^{lambda h}, not the sampling's doing).
        "Does not damp" is up to NEUTRAL x the fastest |lambda|: the neutral directions are 0 only up to
        roundoff (the discrete states; in 3-D the object's quaternion norm, which nothing depends on:
        R is built from q/|q|), and e^{lambda h} of a -1e-15 would otherwise count as a mode at rho = 1."""
        mu, V = np.linalg.eig(self.one_step(h, algorithm))
        cont = self.continuous
        own = cont[cont.real >= -NEUTRAL * np.max(np.abs(cont), initial=0.0)]
        keep = np.array([not np.any(np.abs(m - np.exp(own * h)) < 0.1 * np.abs(own) * h + 1e-9) for m in mu])
        return mu[keep], V[:, keep]

    def radius(self, h: float, algorithm: str) -> float:
        mu, _ = self.sampling_eigs(h, algorithm)
        return float(np.max(np.abs(mu)))

    def critical_step(self, algorithm: str, h_lo: float = 1e-6, h_hi: float = 0.1, rtol: float = 1e-4) -> float:
        """Largest h with rho <= 1: grow a bracket from h_lo, then bisect (geometrically); kept per
        linearisation state."""
        key = (algorithm, h_lo, h_hi, rtol)
        if key not in self._critical:
            self._critical[key] = self._critical_step(algorithm, h_lo, h_hi, rtol)
        return self._critical[key]

    def _critical_step(self, algorithm, h_lo, h_hi, rtol) -> float:
        if self.radius(h_lo, algorithm) > 1.0:
            return 0.0
        h = h_lo
        while h < h_hi and self.radius(2 * h, algorithm) <= 1.0:
            h *= 2
        lo, hi = h, min(2 * h, h_hi)
        if self.radius(hi, algorithm) <= 1.0:
            return hi
        while hi / lo - 1 > rtol:
            mid = np.sqrt(lo * hi)
            lo, hi = (mid, hi) if self.radius(mid, algorithm) <= 1.0 else (lo, mid)
        return float(lo)

    def limiting_mode(self, h: float, algorithm: str) -> Mode:
        """The continuous closed-loop mode that leaves the unit circle at the critical step h_c: the one
        whose eigenvector is most nearly parallel to the one-step map's dominant one just beyond h_c (at
        h if no step is stable), named by the joint velocity it moves most; its eigenvalue in the one-step map
        at h. In 2-D it is the fastest mode, the held damping term of one joint; in 3-D an oscillation of
        the estimators, while the fastest, the tips' rolling contact ringing at ~3560 rad/s in paper_3d,
        is the plant's own and barely moved by the law (the sampling leaves it alone)."""
        lam, V = np.linalg.eig(self.A + self.B @ self.KC)
        h_c = self.critical_step(algorithm)
        # just beyond h_c the mode that crossed is the only one outside the unit circle (at h_c itself a
        # slow mode's e^{lambda h} ~ 1 - 1e-7 may still be the largest)
        mu_c, W = self.sampling_eigs(1.01 * h_c if h_c > 0 else h, algorithm)
        w = W[:len(lam), int(np.argmax(np.abs(mu_c)))]         # the plant states (Jacobi's map holds u too)
        overlap = np.abs(V.conj().T @ w) / (np.linalg.norm(V, axis=0) * max(np.linalg.norm(w), 1e-300))
        k = int(np.argmax(overlap))
        pole = lam[k]
        fingers = [n for n in self.x_names if n in self.gains]
        v = np.abs(V[[self.x_names.index(n) for n in fingers], k])
        state = fingers[int(np.argmax(v))]
        finger, var = state.split(".", 1)
        joint = int(var[var.index("[") + 1: -1])
        c = self.gains[state]
        mu, _ = self.sampling_eigs(h, algorithm)
        mode = Mode(complex(mu[int(np.argmax(np.abs(mu)))]), finger, joint, state, c, c / abs(pole.real),
                    float(pole.real), float(abs(pole.imag)))
        if mode.oscillatory:
            mode.term, mode.sensitivity = self._frequency_gain(pole)
        return mode

    def _frequency_gain(self, pole: complex) -> tuple[str, float]:
        """The law's gain (f_d, c, gamma) whose change moves the oscillation's frequency most, and
        d ln omega / d ln gain (about -1/2 for an estimator's gain: stiffness r^2/gamma or g^2/(4 gamma))."""
        best, y = ("", 0.0), self.C @ self.x_lin
        for k, name in enumerate(self._gain_names):
            base = name.rsplit(".", 1)[-1].split("[")[0]
            if not (base in ("f_d", "c", "c_q20") or base.startswith("gamma")) or self._law_p[k] == 0:
                continue
            p = self._law_p.copy()
            p[k] *= 1.01
            lam = np.linalg.eigvals(self.A + self.B @ np.array(self._K_of_p(y, p)) @ self.C)
            moved = lam[int(np.argmin(np.abs(lam - pole)))]
            s = (np.log(abs(moved.imag)) - np.log(abs(pole.imag))) / np.log(1.01)
            if abs(s) > abs(best[1]):
                best = (name, float(s))
        return best


def _rest_state(problem: Problem, names: list[str], r=None):
    """The plant state at the end of the monolithic run r (run now if None), or (None, t, why). The
    problem's own solver options: `blindgrasp run`'s DAE, so a warm compile cache runs it compiled
    (paper_3d's 400 s: 12 s, against minutes on CasADi's virtual machine), and a miss runs on the VM
    while the library compiles for the next run (solver/cache.py)."""
    from blindgrasp.solver.prepared import prepare

    if r is None:
        r = prepare(problem).simulate()
    if not r.ok:
        return None, r.time[-1] if len(r.time) else 0.0, f"the monolithic run did not finish ({r.message})"
    return np.array([r[n][-1] for n in names]), float(r.time[-1]), ""


def _gains(ctrl: GraspController) -> dict[str, float]:
    """The law's damping gain of each joint velocity <finger>.qd[k]: c_i of eq. (18) (2-D) and of the
    planar joints in eq. (52); c_q20 on a 3-D finger's base joint (its first joint)."""
    values = dict(zip([q.name for q in ctrl.parameter_list()], ctrl.parameter_vector()))
    gains = {}
    for i, (finger, geom) in enumerate(zip(ctrl.finger_names, ctrl.geometries)):
        base = getattr(geom, "base_joint", False)
        for k in range(ctrl.ports[f"sensor{i + 1}"].size):
            key = f"{ctrl.name}.c_q20" if base and k == 0 else f"{ctrl.name}.c[{i + 1}]"
            gains[f"{finger}.qd[{k + 1}]"] = float(values[key])
    return gains


def check(problem: Problem, h: float, algorithm: str = "gauss-seidel", model: LoopModel | None = None
          ) -> StabilityReport:
    """Is co-simulating `problem` at communication step h with `algorithm` (zero-order hold) stable?

    Linearised at the rest state of the monolithic run (LoopModel(problem); the whole `blindgrasp
    stability` command on a warm cache: paper_2d 0.7 s, paper_3d_card 1.1 s, paper_3d 12.5 s; pass a
    LoopModel to check several steps). Why the rest state: a step just beyond the
    critical one makes |mu| only slightly > 1, so the oscillation needs many steps to grow; the loop
    spends its time at the grasp's rest state, and passes the early transient (where the critical
    step differs by up to 20 %: paper_2d, Jacobi, 0.51 ms at t = 0 against 0.66 ms at rest) too
    quickly for it. Measured on paper_2d over 1 s: Gauss-Seidel holds at 1.25 ms and loses
    contact at 1.35 ms (critical step at rest 1.314 ms), Jacobi holds at 0.65 ms and loses it at
    0.7 ms (0.657 ms)."""
    if algorithm not in ALGORITHMS:
        raise CosimError(f"algorithm {algorithm!r}: expected one of {', '.join(ALGORITHMS)}")
    if not (h > 0 and np.isfinite(h)):
        raise CosimError(f"communication step h = {h!r}: expected a positive number")
    model = model or LoopModel(problem)
    h_crit = model.critical_step(algorithm)
    mode = model.limiting_mode(h, algorithm)
    return StabilityReport(float(h), algorithm, model.radius(h, algorithm), h_crit, mode, model.state)
