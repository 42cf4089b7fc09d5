"""The prediction-window problem of real-time neural control (Bottasso et al. 2006, Eqs. 9-16):
the control network ``NodalNetwork`` and ``NeuralWindow``, the compiled forward sweep (Eq. 12),
co-state sweep (Eq. 13), transversality violation (Eq. 15) and steepest-descent update (Eq. 14).

Beyond the paper's update, which corrects p_c on the window from the current state only, the
network can be trained on a replay of recent states: ``projection_terms`` gives the nodal
violation J_U and the network Jacobian dU/dp_c at each replayed state and ``nodal_hessian`` the
window cost's Hessian in the nodal values, from which the controller takes an affine-projection
step (``NeuralController._project``), so that the network carries what it learnt to the next
state instead of matching the current one only.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from cosim.controllers.mpc.jit import compiled_function
from cosim.controllers.shape_functions import shape_matrix
from cosim.models.integrators import rk4_step


# --------------------------------------------------------------------------------------------
# control network
# --------------------------------------------------------------------------------------------
class NodalNetwork:
    """u_NN(i, p_c): tanh one-hidden-layer network, n_in -> hidden -> n_out (= nu * n_nodes).

    p_c = (vec V [hidden x n_in], vec W [n_out x hidden], a [hidden], b [n_out]) (a, b only
    with ``bias``), column-major.  Output y = out_scale * (W tanh(V i + a) + b), reshaped to
    (nu, n_nodes) column-major (column k = nodal values of node k); with ``bound`` (nu,) the
    nodal values are bound * tanh(y / bound)."""

    def __init__(self, n_in: int, nu: int, n_nodes: int, hidden: int, out_scale, bias: bool,
                 seed: int, bound=None):
        self.bound = None if bound is None else np.repeat(
            np.asarray(bound, float).reshape(nu, 1), n_nodes, 1)
        self.n_in, self.nu, self.n_nodes, self.hidden, self.bias = n_in, nu, n_nodes, hidden, bias
        self.n_out = nu * n_nodes
        self.out_scale = np.repeat(np.asarray(out_scale, float).reshape(nu, 1), n_nodes, 1)
        rng = np.random.default_rng(seed)
        V = rng.normal(0.0, 1.0 / math.sqrt(max(n_in, 1)), size=(hidden, n_in))
        W = np.zeros((self.n_out, hidden))
        parts = [V.ravel(order="F"), W.ravel(order="F")]
        if bias:
            parts += [np.zeros(hidden), np.zeros(self.n_out)]
        self.initial_params = np.concatenate(parts)

    @property
    def n_params(self) -> int:
        n = self.hidden * self.n_in + self.n_out * self.hidden
        return n + (self.hidden + self.n_out if self.bias else 0)

    def nodal_values(self, i, p):
        """Symbolic (nu x n_nodes) nodal values for input i (n_in) and parameters p."""
        o = 0
        V = ca.reshape(p[o:o + self.hidden * self.n_in], self.hidden, self.n_in)
        o += self.hidden * self.n_in
        W = ca.reshape(p[o:o + self.n_out * self.hidden], self.n_out, self.hidden)
        o += self.n_out * self.hidden
        z = ca.mtimes(V, i)
        if self.bias:
            z = z + p[o:o + self.hidden]
            o += self.hidden
        y = ca.mtimes(W, ca.tanh(z))
        if self.bias:
            y = y + p[o:o + self.n_out]
        U = ca.reshape(y, self.nu, self.n_nodes) * ca.DM(self.out_scale)
        if self.bound is not None:  # smooth bound |U| < bound on every nodal value
            U = ca.DM(self.bound) * ca.tanh(U / ca.DM(self.bound))
        return U


# --------------------------------------------------------------------------------------------
# the window problem: forward sweep, co-state sweep, gradient, update (one Function)
# --------------------------------------------------------------------------------------------
#: regularisation of the normalised step (|i|^2 of the normalised network input below which the
#: step stops growing): 1e-4 = a state 1 % of x_scale from the reference
NLMS_EPS = 1e-4


class NeuralWindow:
    """Compiled Functions of the prediction-window problem for one reduced model.

    f: casadi Function (x, u, w, p_m) -> xdot (the adaptive reduced model; p_m may be empty).
    K (nu x nx), Q (nx x nx), R (nu x nu), x_ref (nx), u_ref (nu): reference LQR and cost.
    window Tp (s), grid_step h (s), shape kind and n_nodes, network ``net``; ``iterations``
    steepest-descent steps per update, each limited to ||delta p_c|| <= max_step (None: off);
    terminal_weight P (nx x nx) adds (x_N - x*)' P (x_N - x*) to J (None: no terminal cost),
    and the co-state sweep then starts from lambda_N = 2 P (x_N - x*).  ``replay`` M > 0 adds
    ``projection_terms`` for the network training of ``affine_projection_step`` over M states.

    Functions (inputs x0 [nx], w [nw], p_c [n_pc], p_m [n_pm], and eta for ``update``):
      cost(x0, w, p_c, p_m) -> J                               forward sweep only
      sweep(x0, w, p_c, p_m) -> (J, J_pc, X [nx x N+1], U [nu x N], Lambda [nx x N+1])
      terms(x0, w, p_c, p_m) -> (J, J_pc, J_U [nu x n_nodes])  J_U = dJ/d(nodal values): the
          transversality violation in the shape-function space, independent of the network
      nodal_sweep_at(x0, w, U [nu x n_nodes], p_m) -> J_U   for given nodal values
      nodal_hessian(x0, w, p_c, p_m) -> H [n x n]    d2J/dU2 (U the n = nu n_nodes nodal
          values, column-major) at the network's output
      projection_terms(X [nx x M], W [nw x M], p_c, p_m) -> (E_U [n x M], G [n M x n_pc]):
          column j of E_U = J_U at state j, rows n j .. n j + n - 1 of G = dU/dp_c there
      update(x0, w, p_c, p_m, eta)
          -> (u0 [nu], p_c_new, |J_pc|, J, |J_pc| at p_c_new, |J_U|, |J_U| at p_c_new, on)
          one call per control step; norms and J at the current state x0; on = 1 when the
          correction is in u0 (with ``gate``: only where the window cost predicted with it is
          below the reference controller's alone; else u0 = u_ref(x0))
      adaptive_update(x0, w, p_c, p_m, eta, X, Xdot, U, W, mask, eta_m)
          -> (update's outputs, p_m_new, E)   with ``trainer`` (see ``defect_trainer``):
          the defect-network training step first, then ``update`` with the new p_m.
    """

    def __init__(self, f: ca.Function, K, Q, R, x_ref, u_ref, x_scale, window: float,
                 grid_step: float, shape: str, n_nodes: int, net: NodalNetwork,
                 iterations: int = 1, max_step: float | None = None, jit: bool = False,
                 trainer: ca.Function | None = None, terminal_weight=None,
                 normalized: bool = False, step_rule: str = "fixed", replay: int = 0,
                 gate: bool = False, gate_margin: float = 0.0, nlms_eps: float = NLMS_EPS,
                 gate_terminal=None):
        if step_rule not in ("fixed", "cauchy"):
            raise ValueError(f"step_rule must be 'fixed' or 'cauchy', got '{step_rule}'")
        #: "cauchy": step eta g'g / g'Hg along -g (H the window cost's Hessian in p_c)
        self._cauchy = step_rule == "cauchy"
        #: the correction is applied only where it lowers the predicted window cost
        self._gate = bool(gate)
        #: ... and by more than this fraction of the reference controller's predicted cost
        self._gate_margin = float(gate_margin)
        #: S of the gate's terminal cost (None: the window cost as it is)
        self._S_gate = None if gate_terminal is None else ca.DM(gate_terminal)
        self.nx, self.nu = f.size1_in(0), f.size1_in(1)
        #: P (nx x nx) of the terminal cost (x_N - x*)' P (x_N - x*), or None (Eq. 2 as printed)
        self._P = None if terminal_weight is None else ca.DM(terminal_weight)
        self._xs = ca.DM(x_scale)
        self._normalized = bool(normalized)
        self._nlms_eps = float(nlms_eps)
        self.nw, self.npm = f.size1_in(2), f.size1_in(3)
        self.N = N = max(1, int(round(window / grid_step)))
        self.h = window / N
        self.window = window
        self.net = net
        self.phi = shape_matrix(shape, n_nodes, np.arange(N) * self.h, window)  # (N, n_nodes)
        self._K, self._xr, self._ur = ca.DM(K), ca.DM(x_ref), ca.DM(u_ref)
        self.stage, self.adjoint = self._grid_step(f, ca.DM(Q), ca.DM(R))
        self.nodal, self._nodal_vjp = self._network(ca.DM(x_scale), n_nodes)
        self._fwd = self.stage.mapaccum("forward_sweep", N)
        self._bwd = self.adjoint.mapaccum("costate_sweep", N)
        self._jit = bool(jit)
        X0, Wd = ca.MX.sym("x0", self.nx), ca.MX.sym("w", self.nw)
        PC, PM = ca.MX.sym("p_c", net.n_params), ca.MX.sym("p_m", self.npm)
        J, J_pc, Xt, Ut, Lam, J_U = self._sweep(X0, Wd, PC, PM)
        self.nodal_hessian = self._nodal_hessian_function()
        self.projection_terms = self._compiled(self._projection_function(int(replay))) if replay \
            else None
        self.sweep = ca.Function("neural_sweep", [X0, Wd, PC, PM], [J, J_pc, Xt, Ut, Lam],
                                 ["x0", "w", "p_c", "p_m"], ["J", "J_pc", "X", "U", "Lambda"])
        self.terms = ca.Function("neural_terms", [X0, Wd, PC, PM], [J, J_pc, J_U],
                                 ["x0", "w", "p_c", "p_m"], ["J", "J_pc", "J_U"])
        self.cost = ca.Function("neural_cost", [X0, Wd, PC, PM],
                                [self._sweep(X0, Wd, PC, PM, with_costates=False)[0]],
                                ["x0", "w", "p_c", "p_m"], ["J"])
        # only the Function the controller calls is compiled (jit); the other stays an MX graph
        self.update = self._update_function(iterations, max_step)
        self.adaptive_update = None
        if trainer is None:
            self.update = self._compiled(self.update)
        else:
            self.adaptive_update = self._compiled(self._adaptive_function(trainer))

    def _compiled(self, f: ca.Function) -> ca.Function:
        """``f`` compiled to C and cached by content (``controllers.mpc.jit``) with ``jit``,
        else ``f`` itself: a second controller with the same window loads the library."""
        return compiled_function(f) if self._jit else f

    # --- one grid step (SX): state map Psi, stage cost L, and its adjoint ------------------
    def _grid_step(self, f: ca.Function, Q: ca.DM, R: ca.DM) -> tuple[ca.Function, ca.Function]:
        nx, nu, h = self.nx, self.nu, self.h
        x, v = ca.SX.sym("x", nx), ca.SX.sym("v", nu)
        w, pm = ca.SX.sym("w", self.nw), ca.SX.sym("p_m", self.npm)
        lam = ca.SX.sym("lam", nx)
        u = self._ur - ca.mtimes(self._K, x - self._xr) + v   # held over the RK4 step
        x_next = rk4_step(f, x, h, u, w, pm)
        dx, du = x - self._xr, u - self._ur
        L = h * (ca.bilin(Q, dx, dx) + ca.bilin(R, du, du))
        stage = ca.Function("stage", [x, v, w, pm], [x_next, L, u])
        hamilton = L + ca.dot(lam, x_next)  # discrete Hamiltonian of step k
        adjoint = ca.Function("costate_step", [lam, x, v, w, pm],
                              [ca.gradient(hamilton, x), ca.gradient(hamilton, v)])
        return stage, adjoint

    # --- network and its vector-Jacobian product (SX) --------------------------------------
    def _network(self, xs: ca.DM, n_nodes: int) -> tuple[ca.Function, ca.Function]:
        x0, w = ca.SX.sym("x0", self.nx), ca.SX.sym("w", self.nw)
        pc = ca.SX.sym("p_c", self.net.n_params)
        seed = ca.SX.sym("seed", self.nu, n_nodes)
        U_nn = self.net.nodal_values(ca.vertcat((x0 - self._xr) / xs, w), pc)
        nodal = ca.Function("nodal", [x0, w, pc], [U_nn])
        nodal_vjp = ca.Function("nodal_vjp", [x0, w, pc, seed],
                                [ca.gradient(ca.dot(U_nn, seed), pc)])
        return nodal, nodal_vjp

    def _sweep(self, X0, Wd, PC, PM, with_costates: bool = True):
        """(J, J_pc, X, U, Lambda, J_U) as MX expressions (Eqs. 12, 13, 15)."""
        J, Xt, Ut, Lam, J_U = self._nodal_sweep(X0, Wd, self.nodal(X0, Wd, PC), PM,
                                                with_costates)
        if not with_costates:
            return J, None, None, None, None, None
        J_pc = self._nodal_vjp(X0, Wd, PC, J_U)  # Eq. 15
        return J, J_pc, Xt, Ut, Lam, J_U

    def _nodal_sweep(self, X0, Wd, Unn, PM, with_costates: bool = True):
        """(J, X, U, Lambda, J_U) for the nodal values Unn (nu x n_nodes), as MX expressions."""
        N, nx = self.N, self.nx
        phi = ca.DM(self.phi)
        Vseq = ca.mtimes(Unn, phi.T)  # (nu, N): v_k = U_NN phi(tau_k)
        Wr, PMr = ca.repmat(Wd, 1, N), ca.repmat(PM, 1, N)
        Xn, Ls, Us = self._fwd(X0, Vseq, Wr, PMr)  # Eq. 12: x_1..x_N
        Xk = ca.horzcat(X0, Xn[:, :N - 1]) if N > 1 else X0
        J = ca.sum2(Ls)
        lam_N = ca.MX.zeros(nx)  # Eq. 13b
        if self._P is not None:  # terminal cost and its co-state
            dxN = Xn[:, N - 1] - self._xr
            J = J + ca.bilin(self._P, dxN, dxN)
            lam_N = ca.mtimes(self._P + self._P.T, dxN)
        if not with_costates:
            return J, None, None, None, None
        # Eq. 13: backward from lambda_N, over k = N-1..0
        rev = list(range(N - 1, -1, -1))
        Lrev, Grev = self._bwd(lam_N, Xk[:, rev], Vseq[:, rev], Wr, PMr)
        Gseq = Grev[:, rev]  # dJ/dv_k (nu, N)
        Lam = ca.horzcat(Lrev[:, rev], lam_N)  # lambda_0..lambda_N
        J_U = ca.mtimes(Gseq, phi)  # dJ/d(nodal values) (nu, n_nodes)
        return J, ca.horzcat(X0, Xn), Us, Lam, J_U

    # --- the network training over several states (affine projection) ----------------------
    def _nodal_hessian_function(self) -> ca.Function:
        """(x0, w, p_c, p_m) -> d2J/dU2 at U = the network's nodal values (forward over the
        co-state sweep)."""
        X0, Wd = ca.MX.sym("x0", self.nx), ca.MX.sym("w", self.nw)
        PC, PM = ca.MX.sym("p_c", self.net.n_params), ca.MX.sym("p_m", self.npm)
        Us = ca.MX.sym("U", self.nu, self.net.n_nodes)
        J_U = self._nodal_sweep(X0, Wd, Us, PM)[4]
        #: (x0, w, U [nu x n_nodes], p_m) -> J_U: the violation for given nodal values
        self.nodal_sweep_at = ca.Function("nodal_terms_at", [X0, Wd, Us, PM], [J_U],
                                          ["x0", "w", "U", "p_m"], ["J_U"])
        hess = ca.Function("nodal_hessian_at", [X0, Wd, Us, PM],
                           [ca.jacobian(ca.vec(J_U), ca.vec(Us))])
        return ca.Function("neural_nodal_hessian", [X0, Wd, PC, PM],
                           [hess(X0, Wd, self.nodal(X0, Wd, PC), PM)],
                           ["x0", "w", "p_c", "p_m"], ["H"])

    def _projection_function(self, M: int) -> ca.Function:
        """(X [nx x M], W [nw x M], p_c, p_m) -> (E_U [n x M], G [n M x n_pc]): the nodal
        transversality violation J_U and the network Jacobian dU/dp_c at each of M states."""
        X0, Wd = ca.MX.sym("x0", self.nx), ca.MX.sym("w", self.nw)
        PC, PM = ca.MX.sym("p_c", self.net.n_params), ca.MX.sym("p_m", self.npm)
        J_U = self._sweep(X0, Wd, PC, PM)[5]
        x, w, pc = ca.SX.sym("x", self.nx), ca.SX.sym("w", self.nw), ca.SX.sym("p_c", self.net.n_params)
        dU = ca.Function("nodal_jacobian", [x, w, pc],
                         [ca.jacobian(ca.vec(self.nodal(x, w, pc)), pc)])
        one = ca.Function("projection_term", [X0, Wd, PC, PM], [ca.vec(J_U), dU(X0, Wd, PC)])
        Xs, Ws = ca.MX.sym("X", self.nx, M), ca.MX.sym("W", self.nw, M)
        E, G = one.map(M)(Xs, Ws, PC, PM)
        Gs = ca.vertcat(*[G[:, j * self.net.n_params:(j + 1) * self.net.n_params]
                          for j in range(M)])
        return ca.Function("neural_projection_terms", [Xs, Ws, PC, PM], [E, Gs],
                           ["X", "W", "p_c", "p_m"], ["E_U", "G"])

    def _update_function(self, iterations: int, max_step: float | None) -> ca.Function:
        """The real-time update: ``iterations`` x (forward, backward, steepest descent), u(0)."""
        X0, Wd = ca.MX.sym("x0", self.nx), ca.MX.sym("w", self.nw)
        PC, PM = ca.MX.sym("p_c", self.net.n_params), ca.MX.sym("p_m", self.npm)
        ETA = ca.MX.sym("eta")
        cauchy = self._cauchy_length() if self._cauchy else None
        eta = ETA
        if self._normalized:  # normalised steepest descent (NLMS): eta / (eps + |i|^2)
            i2 = ca.sumsqr((X0 - self._xr) / self._xs) + ca.sumsqr(Wd)
            eta = ETA / (self._nlms_eps + i2)
        J0, g0, U0 = self.terms(X0, Wd, PC, PM)  # the network as it arrives at x0
        pc_it = PC
        for it in range(max(1, int(iterations))):
            gi = g0 if it == 0 else self._sweep(X0, Wd, pc_it, PM)[1]
            step = eta * gi
            if self._cauchy:  # exact minimiser along -g of the window cost's quadratic model
                step = ETA * cauchy(X0, Wd, pc_it, PM) * gi
            if max_step is not None:  # trust region on the steepest-descent step
                step = step * ca.fmin(1, max_step / (ca.norm_2(step) + 1e-300))
            pc_it = pc_it - step  # Eq. 14
        U_new = self.nodal(X0, Wd, pc_it)
        on = self._gate_open(X0, Wd, U_new, PM) if self._gate else ca.MX(1)
        v0 = ca.if_else(on, ca.mtimes(U_new, ca.DM(self.phi)[0, :].T), ca.MX.zeros(self.nu))
        u0 = self._ur - ca.mtimes(self._K, X0 - self._xr) + v0
        # the violation left in the control actually applied (the window at p_c_new)
        _, g1, U1 = self.terms(X0, Wd, pc_it, PM)
        outs = [u0, pc_it, ca.norm_2(g0), J0, ca.norm_2(g1), ca.norm_fro(U0), ca.norm_fro(U1),
                on]
        return ca.Function("neural_update", [X0, Wd, PC, PM, ETA], outs,
                           ["x0", "w", "p_c", "p_m", "eta"], list(UPDATE_OUTPUTS))

    def _gate_open(self, X0, Wd, U_new, PM):
        """1 where the window cost predicted with the network's correction U_new is below the
        reference controller's alone (zero correction) by more than the fraction gate_margin
        of it, else 0 (also for a non-finite cost)."""
        J_on = self._gate_cost(X0, Wd, U_new, PM)
        J_off = self._gate_cost(X0, Wd, ca.MX.zeros(self.nu, self.net.n_nodes), PM)
        return J_on < (1.0 - self._gate_margin) * J_off

    def _gate_cost(self, X0, Wd, Unn, PM):
        """The gate's cost of the nodal values Unn: the window cost, plus
        (x_N - x*)' S_gate (x_N - x*) when ``gate_terminal`` S_gate is given (and no terminal
        weight is in the window cost already)."""
        if self._P is not None or self._S_gate is None:
            return self._nodal_sweep(X0, Wd, Unn, PM, with_costates=False)[0]
        N = self.N
        Vseq = ca.mtimes(Unn, ca.DM(self.phi).T)
        Xn, Ls, _ = self._fwd(X0, Vseq, ca.repmat(Wd, 1, N), ca.repmat(PM, 1, N))
        dxN = Xn[:, N - 1] - self._xr
        return ca.sum2(Ls) + ca.bilin(self._S_gate, dxN, dxN)

    def _cauchy_length(self) -> ca.Function:
        """(x0, w, p_c, p_m) -> g'g / g'Hg (0 where g'Hg <= 0), g = J_pc, Hg by forward mode."""
        X0, Wd = ca.MX.sym("x0", self.nx), ca.MX.sym("w", self.nw)
        PC, PM = ca.MX.sym("p_c", self.net.n_params), ca.MX.sym("p_m", self.npm)
        g = self._sweep(X0, Wd, PC, PM)[1]
        curv = ca.dot(g, ca.jtimes(g, PC, g))
        length = ca.if_else(curv > 0, ca.sumsqr(g) / (curv + 1e-300), 0)
        return ca.Function("cauchy_length", [X0, Wd, PC, PM], [length])

    def _adaptive_function(self, trainer: ca.Function) -> ca.Function:
        """Defect training (Eqs. 6-8), then the control update with the new p_m: one call."""
        X0, Wd = ca.MX.sym("x0", self.nx), ca.MX.sym("w", self.nw)
        PC, PM = ca.MX.sym("p_c", self.net.n_params), ca.MX.sym("p_m", self.npm)
        ETA = ca.MX.sym("eta")
        names = [trainer.name_in(i) for i in range(1, trainer.n_in())]
        t_in = [ca.MX.sym(trainer.name_in(i), trainer.sparsity_in(i))
                for i in range(1, trainer.n_in())]
        PM_new, E = trainer(PM, *t_in)
        outs = self.update(X0, Wd, PC, PM_new, ETA)
        return ca.Function("adaptive_neural_update", [X0, Wd, PC, PM, ETA, *t_in],
                           [*outs, PM_new, E], ["x0", "w", "p_c", "p_m", "eta", *names],
                           [*UPDATE_OUTPUTS, "p_m_new", "E"])


#: outputs of ``NeuralWindow.update``, in order
UPDATE_OUTPUTS = ("u0", "p_c_new", "transversality_norm", "J", "transversality_norm_applied",
                  "nodal_gradient_norm", "nodal_gradient_norm_applied", "correction_on")
