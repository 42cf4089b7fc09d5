"""The replay training of the neural controller's network (``NeuralSettings.replay_states``):
after each update the network is also trained on the last R new measured states by an
affine-projection step, so that it carries what it learnt to the next state.  A mixin of
``cosim.controllers.neural_control.NeuralController`` (it uses the controller's ``window``,
``net``, ``model``, ``p_m``, ``p`` and the ring buffer ``_replay`` set up there)."""
from __future__ import annotations

import numpy as np


class ReplayTraining:
    """``_remember`` (keep a state in the replay buffer) and ``_project`` (the affine-projection
    step over the current and the replayed states) of ``NeuralController``."""

    def _remember(self, x0: np.ndarray, w: np.ndarray) -> None:
        """Keep every ``replay_stride``-th new measured state in the replay ring buffer."""
        self._replay_count += 1
        if (self._replay_count - 1) % int(self.p("replay_stride")):
            return
        j = self._replay_next
        self._replay[0][:, j], self._replay[1][:, j], self._replay[2][j] = x0, w, True
        self._replay_next = (j + 1) % self._replay[0].shape[1]

    def _project(self, x0: np.ndarray, w: np.ndarray, p_c: np.ndarray, eta: float) -> np.ndarray:
        """Train the network on the current and the replayed states: affine-projection steps
        (Ozeki & Umeda 1984, the multi-input generalisation of NLMS) on the transversality
        violations.  At each state j the nodal target step is e_j = -H^-1 J_U(x_j) (H the window
        cost's Hessian in the nodal values at rest, x = x*: the Newton step of the window
        problem linearised there), and
        delta p_c = eta G' (G G' + delta I)^-1 e with G the stacked network Jacobians dU/dp_c:
        the smallest change of the weights that moves the network's output at every replayed
        state by its step at once.  Steepest descent on the states' mean window cost would move
        the direction the replay barely spans, the difference between consecutive states, at
        (|x_k - x_k-1| / |x_k|)^2 of its speed along x_k: ~1e-3 on the Fig. 6 run.

        The step rests on the linearisation dU = G delta, and the replayed states are
        consecutive, so G is nearly rank deficient (singular values 0.005-80 on the Fig. 6 run):
        the step amplifies differences between the states' targets by up to 1/sigma_min.  Each
        step is therefore halved until the network's nodal values move as G delta predicts
        (``_linear_range``).  Without that test, from theta = (0.2, -0.1) rad one step of
        ||delta|| = 161 left the linear range at t = 0.18 s, saturated the hidden layer and the
        v_max bound (G -> 0) and the next solve gave ||delta|| = 3e6 and a NaN window cost."""
        Xr, Wr, filled = self._replay
        keep = np.concatenate([[True], filled])
        X = np.column_stack([x0, Xr])
        W = np.column_stack([w, Wr]) if w.size else np.zeros((0, X.shape[1]))
        n = self.model.nu * self.net.n_nodes
        rows = np.repeat(keep, n)
        delta = float(self.p("replay_regularization"))
        for _ in range(int(self.p("replay_iterations"))):
            E, G = (np.array(a) for a in self.window.projection_terms(X, W, p_c, self.p_m))
            e = -(self._H_inv @ E[:, keep]).ravel(order="F")
            G = G[rows]
            A = G @ G.T
            A[np.diag_indices_from(A)] += delta * np.mean(np.diag(A)) + 1e-300
            step = self._linear_range(X[:, keep], W[:, keep], p_c,
                                      eta * (G.T @ np.linalg.solve(A, e)), G)
            p_c = p_c + step
        return p_c

    def _linear_range(self, X, W, p_c, step, G, tol: float = 0.5, halvings: int = 30):
        """``step`` halved until the network's nodal values at the states X move as its
        linearisation G step predicts, to ``tol`` relative (a trust-region acceptance test)."""
        M = X.shape[1]
        nodal = self.window.nodal.map(M)
        U0 = np.array(nodal(X, W, p_c)).ravel(order="F")
        for _ in range(halvings):
            pred = G @ step
            change = np.array(nodal(X, W, p_c + step)).ravel(order="F") - U0
            if np.linalg.norm(change - pred) <= tol * np.linalg.norm(pred):
                return step
            step = 0.5 * step
        return np.zeros_like(step)
