"""Build the condensed DCM MPC of Sec. IV-C (eqs. 18-19): parameters, window data, QP matrices.

Indexing (shared by every MPC solver in this package). A window of ``N`` steps covers plan
samples ``0 .. N`` of the reverse-time plan, i.e. ``N + 1`` samples:

* sample 0 carries the *measured* state x_0 = (xi_0, xi_dot_0); it is not a decision.
* the inputs u_0 .. u_{N-1} (DCM acceleration [m/s^2]) move x_k to x_{k+1} (eq. 18).
* the paper's v_xi stacks A^1 .. A^N, i.e. states x_1 .. x_N, compared with plan samples
  1 .. N of (dcm, dcm_dot); F = f S_N weights only x_N against plan sample N.
* the paper's v_y uses C_1 .. C_N, i.e. VRP outputs y_1 .. y_N compared with plan samples
  1 .. N of vrp. y_0 = C_0 x_0 is fixed by the measured state and is not in the cost.

All arrays of the window therefore have ``N + 1`` rows, row k being plan sample k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.errors import ConfigError


@dataclass(frozen=True)
class MpcParams:
    """Weights and window length of eq. 19; defaults are the paper's (Sec. IV-C).

    horizon: window length N [samples of the plan grid], >= 1.
    vrp_weight: Q = q I on the VRP error [1/m^2], >= 0.
    input_weight: R = r I on the DCM acceleration, > 0 (makes the QP strictly convex).
    terminal_dcm_weight: F = f S_N on the final DCM position error, >= 0.
    terminal_dcm_velocity_weight: F = f S_N on the final DCM velocity error, >= 0.
    """

    horizon: int = 100
    vrp_weight: float = 1.0
    input_weight: float = 1e-4
    terminal_dcm_weight: float = 1e6
    terminal_dcm_velocity_weight: float = 1e6

    def __post_init__(self):
        if isinstance(self.horizon, bool) or int(self.horizon) != self.horizon or self.horizon < 1:
            raise ConfigError("horizon", f"must be an integer >= 1, got {self.horizon!r}")
        object.__setattr__(self, "horizon", int(self.horizon))
        for name in ("vrp_weight", "terminal_dcm_weight", "terminal_dcm_velocity_weight"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value < 0:
                raise ConfigError(name, f"must be a finite non-negative weight, got {value:g}")
            object.__setattr__(self, name, value)
        r = float(self.input_weight)
        if not np.isfinite(r) or r <= 0:
            raise ConfigError("input_weight", f"must be a finite positive weight, got {r:g}")
        object.__setattr__(self, "input_weight", r)


def _frozen(a, shape_tail: tuple[int, ...], name: str, rows: int | None = None) -> np.ndarray:
    arr = np.array(a, dtype=float)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        raise ConfigError(name, f"must have shape (K{''.join(', ' + str(s) for s in shape_tail)}), got {arr.shape}")
    if rows is not None and arr.shape[0] != rows:
        raise ConfigError(name, f"must have {rows} rows, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, "must be finite")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class MpcWindow:
    """Data of one MPC window: plan samples 0 .. N (see module docstring).

    omega, omega_dot: (N+1,) natural frequency [1/s] and its rate [1/s^2]; omega > 0 and
        omega^2 - omega_dot > 0 (eq. 10 controllable).
    dcm, dcm_dot, vrp: (N+1, 3) reverse-time reference [m], [m/s], [m].
    xi0, xi_dot0: (3,) measured DCM and DCM velocity at sample 0.
    dt: sample period [s].
    """

    omega: np.ndarray
    omega_dot: np.ndarray
    dcm: np.ndarray
    dcm_dot: np.ndarray
    vrp: np.ndarray
    xi0: np.ndarray
    xi_dot0: np.ndarray
    dt: float

    def __post_init__(self):
        om = np.array(self.omega, dtype=float).reshape(-1)
        if om.size < 2:
            raise ConfigError("omega", f"window needs >= 2 samples (N >= 1), got {om.size}")
        rows = om.size
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("omega", _frozen(om, (), "omega"))
        set_("omega_dot", _frozen(np.reshape(self.omega_dot, -1), (), "omega_dot", rows))
        for name in ("dcm", "dcm_dot", "vrp"):
            set_(name, _frozen(getattr(self, name), (3,), name, rows))
        for name in ("xi0", "xi_dot0"):
            v = np.array(getattr(self, name), dtype=float).reshape(-1)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ConfigError(name, f"must be 3 finite numbers, got {getattr(self, name)!r}")
            v.setflags(write=False)
            set_(name, v)
        dt = float(self.dt)
        if not np.isfinite(dt) or dt <= 0:
            raise ConfigError("dt", f"must be positive, got {dt:g}")
        set_("dt", dt)
        if np.any(self.omega <= 0):
            k = int(np.argmax(self.omega <= 0))
            raise ConfigError("omega", f"must be positive on the window, got {self.omega[k]:g} at sample {k}")
        lam = self.omega**2 - self.omega_dot
        if np.any(lam <= 0):
            k = int(np.argmax(lam <= 0))
            raise ConfigError("omega_dot", f"omega^2 - omega_dot must be positive, got {lam[k]:g} at sample {k}")

    @property
    def n(self) -> int:
        """Window length N (number of MPC steps)."""
        return self.omega.size - 1

    @classmethod
    def from_plan_arrays(cls, horizon: int, omega, omega_dot, dcm, dcm_dot, vrp, xi0, xi_dot0,
                         dt: float, start: int = 0) -> "MpcWindow":
        """Slice samples ``start .. start + horizon`` of a plan sampled on a uniform grid.

        Raises ConfigError(``horizon``) when the plan is shorter than the window.
        """
        omega = np.asarray(omega, dtype=float).reshape(-1)
        if start < 0 or start + horizon + 1 > omega.size:
            raise ConfigError("horizon", f"window of N = {horizon} steps from sample {start} needs "
                                         f"{start + horizon + 1} plan samples, the plan has {omega.size}")
        sl = slice(start, start + horizon + 1)
        return cls(omega[sl], np.asarray(omega_dot).reshape(-1)[sl], np.asarray(dcm)[sl],
                   np.asarray(dcm_dot)[sl], np.asarray(vrp)[sl], xi0, xi_dot0, dt)


def transition(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A (2, 2), B (2,) of the double integrator of eq. 18 (state (xi, xi_dot), input xi_ddot)."""
    return np.array([[1.0, dt], [0.0, 1.0]]), np.array([0.5 * dt * dt, dt])


def output_rows(omega: np.ndarray, omega_dot: np.ndarray) -> np.ndarray:
    """C_k = [1, -omega_k / (omega_k^2 - omega_dot_k)] of eq. 18 for every sample -> (K, 2).

    y = C_k x is the VRP of eq. 10 solved for r_vrp: r = xi - xi_dot / (omega - omega_dot/omega).
    """
    omega = np.asarray(omega, dtype=float)
    return np.stack([np.ones_like(omega), -omega / (omega**2 - np.asarray(omega_dot, dtype=float))], axis=1)


@dataclass(frozen=True)
class CondensedMpc:
    """The QP of eq. 19 in the inputs v_u, one column per axis (x, y, z share the matrices).

    minimise 1/2 u^T H u + g_a^T u for each axis a (columns of ``gradient``); the optimum solves
    H u = -g_a, i.e. the paper's A_u v_u = b_u with A_u = H, b_u = -g.

    phi_x0 (2N, 2), phi_xu (2N, N): v_xi = phi_x0 x_0 + phi_xu v_u, rows (xi_k, xi_dot_k), k = 1..N.
    phi_y0 (N, 2),  phi_yu (N, N):  v_y  = phi_y0 x_0 + phi_yu v_u, rows y_k, k = 1..N.
    hessian (N, N), gradient (N, 3), constant (3,): cost of each axis = 1/2 u'Hu + g'u + constant.
    x0 (2, 3): measured state per axis; c0 (2,): C_0 for the VRP at sample 0.
    """

    phi_x0: np.ndarray
    phi_xu: np.ndarray
    phi_y0: np.ndarray
    phi_yu: np.ndarray
    hessian: np.ndarray
    gradient: np.ndarray
    constant: np.ndarray
    x0: np.ndarray
    c0: np.ndarray


def prediction_matrices(omega: np.ndarray, omega_dot: np.ndarray, dt: float):
    """Phi matrices of Sec. IV-C for samples 1..N of a window of N+1 samples.

    Returns phi_x0 (2N, 2), phi_xu (2N, N), phi_y0 (N, 2), phi_yu (N, N).
    """
    n = np.asarray(omega).size - 1
    c = output_rows(omega, omega_dot)
    k = np.arange(1, n + 1)
    # A^m = [[1, m dt], [0, 1]] for the double integrator of eq. 18, so A^m B = [(m + 1/2) dt^2, dt]
    phi_x0 = np.zeros((2 * n, 2))
    phi_x0[0::2, 0], phi_x0[0::2, 1], phi_x0[1::2, 1] = 1.0, k * dt, 1.0  # A^1 .. A^N
    m = k[:, None] - 1 - np.arange(n)[None, :]  # power of A multiplying u_j in x_k (k = 1..N)
    phi_xu = np.zeros((2 * n, n))
    phi_xu[0::2] = np.where(m >= 0, (m + 0.5) * dt * dt, 0.0)  # x_k depends on u_0 .. u_{k-1}
    phi_xu[1::2] = np.where(m >= 0, dt, 0.0)
    phi_y0 = np.einsum("ki,kij->kj", c[1:], phi_x0.reshape(n, 2, 2))
    phi_yu = np.einsum("ki,kij->kj", c[1:], phi_xu.reshape(n, 2, n))
    return phi_x0, phi_xu, phi_y0, phi_yu


def condense(window: MpcWindow, params: MpcParams) -> CondensedMpc:
    """Assemble eq. 19 for all three axes (the paper solves separate QPs per axis; they share H)."""
    n = window.n
    phi_x0, phi_xu, phi_y0, phi_yu = prediction_matrices(window.omega, window.omega_dot, window.dt)
    x0 = np.stack([window.xi0, window.xi_dot0])  # (2, 3)
    q, r = params.vrp_weight, params.input_weight
    f = np.array([params.terminal_dcm_weight, params.terminal_dcm_velocity_weight])
    # F = S_N^T diag(f) S_N: only the last state (rows 2N-2, 2N-1) of v_xi is weighted.
    last = phi_xu[-2:, :]
    hessian = q * phi_yu.T @ phi_yu + last.T @ (f[:, None] * last) + r * np.eye(n)
    y_err0 = phi_y0 @ x0 - window.vrp[1:]  # (N, 3) output error at u = 0
    x_err0 = phi_x0[-2:, :] @ x0 - np.stack([window.dcm[-1], window.dcm_dot[-1]])  # (2, 3)
    gradient = q * phi_yu.T @ y_err0 + last.T @ (f[:, None] * x_err0)
    constant = 0.5 * q * np.sum(y_err0**2, axis=0) + 0.5 * np.sum(f[:, None] * x_err0**2, axis=0)
    c0 = output_rows(window.omega[:1], window.omega_dot[:1])[0]
    return CondensedMpc(phi_x0, phi_xu, phi_y0, phi_yu, hessian, gradient, constant, x0, c0)


@dataclass(frozen=True)
class MpcSolution:
    """Optimal window trajectory; row k is plan sample k (k = 0 is the measured state).

    u: (N, 3) DCM acceleration [m/s^2]; dcm, dcm_dot, vrp: (N+1, 3); cost: (3,) per-axis value of
    eq. 19 (x, y, z); solver: name of the method that produced it.
    """

    u: np.ndarray
    dcm: np.ndarray
    dcm_dot: np.ndarray
    vrp: np.ndarray
    cost: np.ndarray
    solver: str

    @property
    def total_cost(self) -> float:
        return float(np.sum(self.cost))


def rollout(window: MpcWindow, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simulate eq. 18 from the measured state with inputs u (N, 3) -> dcm, dcm_dot, vrp (N+1, 3).

    The double integrator in closed form as running sums (sequential, like the step-by-step
    recursion: xi_dot_{k+1} = xi_dot_k + dt u_k, xi_{k+1} = xi_k + dt xi_dot_k + dt^2/2 u_k),
    vectorised over samples: the step loop cost 0.5 ms at N = 100 (measured).
    """
    u = np.asarray(u, dtype=float).reshape(window.n, 3)
    dt = window.dt
    dcm_dot = np.cumsum(np.vstack([window.xi_dot0, dt * u]), axis=0)
    dcm = np.cumsum(np.vstack([window.xi0, dt * dcm_dot[:-1] + (0.5 * dt * dt) * u]), axis=0)
    c = output_rows(window.omega, window.omega_dot)
    vrp = dcm + c[:, 1:] * dcm_dot  # y = C_k x, C_k = [1, c_k1]
    return dcm, dcm_dot, vrp


def _cost(window: MpcWindow, params: MpcParams, u: np.ndarray, dcm, dcm_dot, vrp) -> np.ndarray:
    cost = 0.5 * params.vrp_weight * np.sum((vrp[1:] - window.vrp[1:]) ** 2, axis=0)
    cost += 0.5 * params.input_weight * np.sum(u**2, axis=0)
    cost += 0.5 * params.terminal_dcm_weight * (dcm[-1] - window.dcm[-1]) ** 2
    cost += 0.5 * params.terminal_dcm_velocity_weight * (dcm_dot[-1] - window.dcm_dot[-1]) ** 2
    return cost


def window_cost(window: MpcWindow, params: MpcParams, u: np.ndarray) -> np.ndarray:
    """Per-axis value of eq. 19 evaluated by simulation (independent of the Phi matrices) -> (3,)."""
    u = np.asarray(u, dtype=float).reshape(window.n, 3)
    return _cost(window, params, u, *rollout(window, u))


def solution_from_inputs(window: MpcWindow, params: MpcParams, u: np.ndarray, solver: str) -> MpcSolution:
    u = np.asarray(u, dtype=float).reshape(window.n, 3)
    dcm, dcm_dot, vrp = rollout(window, u)
    return MpcSolution(u, dcm, dcm_dot, vrp, _cost(window, params, u, dcm, dcm_dot, vrp), solver)


def stationarity_residual(window: MpcWindow, params: MpcParams, u: np.ndarray) -> float:
    """KKT check of eq. 19 by the adjoint (costate) recursion, independent of the Phi matrices.

    With costates lambda_N = dl_N/dx_N and lambda_k = dl_k/dx_k + A^T lambda_{k+1}, the gradient of
    the cost is r u_k + B^T lambda_{k+1}. Returns ||grad(u)|| / ||grad(0)|| (0 when the
    reference is already optimal at u = 0): ~ machine precision at the optimum of the QP.
    """
    def gradient(uu: np.ndarray) -> np.ndarray:
        a, b = transition(window.dt)
        c = output_rows(window.omega, window.omega_dot)
        dcm, dcm_dot, vrp = rollout(window, uu)
        n, q = window.n, params.vrp_weight
        f = np.array([params.terminal_dcm_weight, params.terminal_dcm_velocity_weight])
        lam = q * np.outer(c[n], vrp[n] - window.vrp[n])
        lam += f[:, None] * np.stack([dcm[n] - window.dcm[n], dcm_dot[n] - window.dcm_dot[n]])
        grad = np.zeros((n, 3))
        for k in range(n - 1, -1, -1):
            grad[k] = params.input_weight * uu[k] + b @ lam
            lam = a.T @ lam + q * np.outer(c[k], vrp[k] - window.vrp[k])
        return grad

    u = np.asarray(u, dtype=float).reshape(window.n, 3)
    g0 = np.linalg.norm(gradient(np.zeros_like(u)))
    g = np.linalg.norm(gradient(u))
    return float(g / g0) if g0 > 0 else float(g)
