"""Stability of the sampled loop with the MuJoCo plant (cosim/mujoco_plant.py): the controller held over
the communication step h, MuJoCo's own discrete step linearised by finite differences (mjd_transitionFD).

The same analysis as cosim/stability.py, with MuJoCo's transition in place of the exponential of our DAE:
one MuJoCo step of dt = h / n (n = ceil(h / max_step) substeps, as the slave steps) is, at the grasp's
rest state, ds+ = A ds + B du (s = [qpos, qvel], mjd_transitionFD, centred differences); over the
communication step, with the torques held,

    Phi = A^n,  Gamma = (A^(n-1) + ... + A + I) B
    Gauss-Seidel: s_{k+1} = (Phi + Gamma K) s_k;  Jacobi: [s; u]_{k+1} = [[Phi, Gamma], [K, 0]] [s; u]_k

K = du/ds is the law's Jacobian (cosim.stability.LoopModel: the controller FMU's law, our state names:
MuJoCo's joints carry them). Rest state: the monolithic run's end (as cosim.stability), then settled in
MuJoCo's own contact model for 0.3 s with the law applied every MuJoCo step (the penetrations and the
creep of MuJoCo's soft contacts differ a little from ours); at="initial": the consistent initial state,
where MuJoCo's tips have not yet closed the start gap (docs/mujoco.md: the approach's limit). Modes the loop has without the hold (the
law applied every MuJoCo step: eigenvalues of A + B K with |mu| >= 1 - 1e-9, the object's free
directions) are left out of the spectral radius, as cosim.stability leaves out Re lambda >= 0.
Why MuJoCo's limit differs from ours: the tips' soft contact (k_lin on the tip, ours a rolling
constraint at acceleration level) changes the effective inertia the law's damping sees on the distal
joints, and MuJoCo's semi-implicit step adds its own (small) numerical damping.
"""
from __future__ import annotations

import math

import numpy as np

from blindgrasp.solver import Problem

from .mujoco_plant import MAX_STEP, MujocoSlave, joint_addresses, set_state
from .stability import LoopModel, Mode
from .slave import CosimError

SETTLE = 0.3     # [s] MuJoCo settles into its own rest state from ours, the law applied every step


class MujocoLoopModel(LoopModel):
    """LoopModel's analysis with MuJoCo's discrete plant (see the module docstring)."""

    def __init__(self, problem: Problem, max_step: float = MAX_STEP, at: str = "rest", monolithic=None):
        super().__init__(problem, at=at, monolithic=monolithic)
        self.at = at
        self.max_step = float(max_step)
        self.slave = MujocoSlave(problem, self.max_step, max_step=self.max_step)
        m, plant = self.slave.model, self.slave.plant
        pos, vel = joint_addresses(m, plant)
        nv = m.nv
        # s = [qpos (nq = nv: hinges and slides), qvel] <- our state
        self.P = np.zeros((2 * nv, len(self.x_names)))
        for k, n in enumerate(self.x_names):
            if n in pos:
                self.P[pos[n], k] = 1.0
            elif n in vel:
                self.P[nv + vel[n], k] = 1.0
        act = [m.actuator(i).name for i in range(m.nu)]
        self.U = np.zeros((m.nu, len(self.in_names)))          # MuJoCo ctrl <- our input order
        for i, n in enumerate(act):
            self.U[i, self.in_names.index(n)] = 1.0
        self._settle(self.x_lin, SETTLE if at == "rest" else 0.0)
        self._lin_cache: dict = {}

    def _u(self, x):
        return self.U @ np.array(self.law(self.C @ x)).ravel()

    def _settle(self, x_ours, duration: float):
        import mujoco

        m, d, plant = self.slave.model, self.slave.data, self.slave.plant
        m.opt.timestep = self.max_step
        mujoco.mj_resetData(m, d)
        set_state(m, d, plant, x_ours)
        mujoco.mj_forward(m, d)
        for _ in range(int(round(duration / self.max_step))):
            d.ctrl[:] = self._u(self.slave.state())
            mujoco.mj_step(m, d)
        x = self.slave.state()
        if not np.isfinite(x).all():
            raise CosimError("MuJoCo stability check: the plant did not settle at the rest state")
        self.relinearise(x, f"MuJoCo's rest state (the monolithic run's end, settled {duration:g} s in MuJoCo)"
                         if duration else "the consistent initial state (t = 0; MuJoCo's tips not yet in contact)")
        self.K = self.U @ self.KC @ self.P.T                 # du/ds, MuJoCo's ctrl order
        self._qpos, self._qvel, self._ctrl = d.qpos.copy(), d.qvel.copy(), self._u(x)
        A, B = self._transition(self.max_step)
        mu = np.linalg.eigvals(A + B @ self.K)
        self.continuous = np.log(mu[np.abs(mu) >= 1 - 1e-9].astype(complex)) / self.max_step
        self._fast = np.log(mu.astype(complex)) / self.max_step

    def _transition(self, dt: float):
        """(A, B) of one MuJoCo step dt at the settled state (mjd_transitionFD, centred)."""
        import mujoco

        m, d = self.slave.model, self.slave.data
        m.opt.timestep = dt
        d.qpos[:], d.qvel[:], d.ctrl[:] = self._qpos, self._qvel, self._ctrl
        mujoco.mj_forward(m, d)
        n = 2 * m.nv + m.na
        A, B = np.zeros((n, n)), np.zeros((n, m.nu))
        mujoco.mjd_transitionFD(m, d, 1e-7, True, A, B, None, None)
        return A, B

    def one_step(self, h: float, algorithm: str) -> np.ndarray:
        key = float(h)
        if key not in self._lin_cache:
            n = max(1, math.ceil(h / self.max_step * (1 - 1e-12)))
            A, B = self._transition(h / n)
            G, Ak = np.zeros_like(B), np.eye(len(A))
            for _ in range(n):
                G = G + Ak @ B
                Ak = Ak @ A
            self._lin_cache[key] = (Ak, G)
        Phi, Gamma = self._lin_cache[key]
        if algorithm == "gauss-seidel":
            return Phi + Gamma @ self.K
        nu = Gamma.shape[1]
        return np.block([[Phi, Gamma], [self.K, np.zeros((nu, nu))]])

    def sampling_eigs(self, h: float, algorithm: str):
        mu, V = np.linalg.eig(self.one_step(h, algorithm))
        own = np.exp(self.continuous * h)
        keep = np.array([not np.any(np.abs(m - own) < 1e-6 + 0.1 * np.abs(self.continuous) * h) for m in mu])
        return mu[keep], V[:, keep]

    def limiting_mode(self, h: float, algorithm: str) -> Mode:
        """The mode of the loop with the law applied every MuJoCo step (lambda = log(mu) / dt) whose
        pole is nearest -limit / h_c, limit = 2 (zero-order hold) or 1 (one-step delay): the held
        damping term of one joint, c h_c / I_eff = limit at the critical step h_c (cosim.stability's
        analysis); I_eff = c / |Re lambda|, named by the joint velocity its eigenvector moves most."""
        A, B = self._transition(self.max_step)
        mu, V = np.linalg.eig(A + B @ self.K)
        lam = np.log(mu.astype(complex)) / self.max_step
        h_c = self.critical_step(algorithm)
        limit = 2.0 if algorithm == "gauss-seidel" else 1.0
        k = int(np.argmin(np.abs(lam.real + limit / h_c))) if h_c > 0 else int(np.argmax(np.abs(lam)))
        fingers = [n for n in self.x_names if n in self.gains]
        rows = [int(np.flatnonzero(self.P[:, self.x_names.index(n)])[0]) for n in fingers]
        state = fingers[int(np.argmax(np.abs(V[rows, k])))]
        finger, var = state.split(".", 1)
        joint = int(var[var.index("[") + 1: -1])
        c = self.gains[state]
        mus, _ = self.sampling_eigs(h, algorithm)
        return Mode(complex(mus[int(np.argmax(np.abs(mus)))]), finger, joint, state, c, c / abs(lam[k].real),
                    float(lam[k].real))
