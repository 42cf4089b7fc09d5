"""On-line updates of the defect network's output layer with a stability argument (issue 24,
item 3), beside the paper's steepest-descent step (``DefectNetwork.train_step``, Eqs. 6-8).

The network d = s_out (W' sigma(V' i_n + a) + b) (``cosim.controllers.defect_network``) is linear
in its output layer theta = [W; b] (Nh + 1, no) for fixed hidden weights (V, a):

    d_k / s_out = theta' phi_k,      phi_k = [sigma(V' i_n,k + a); 1]   (Nh + 1,)

so the output layer alone can be fitted by linear adaptive filters whose behaviour is known
(Astrom & Wittenmark, Adaptive Control, 2nd ed. 1995, Sec. 2.2 and 6.3; Ioannou & Sun, Robust
Adaptive Control, 1996, Sec. 4.3 and 4.5).  V and a stay at their random start (``seed``).

``OutputLayerRLS`` -- recursive least squares, one sample at a time, forgetting factor lam:
    g = P phi / (lam + phi' P phi);  theta += g (y - theta' phi)';  P = (P - g phi' P) / lam
    with y = T / s_out.  The a-posteriori error on each sample is lam / (lam + phi' P phi) times
    the a-priori one (never larger), and for a defect the layer can represent, the parameter
    error's P^-1-norm does not grow (Ioannou & Sun, Thm. 4.3.4).  P starts at p0 I (prior: theta
    = 0 with weight 1/p0, a ridge term); with lam < 1 the trace of P is capped at its start value
    (p0 (Nh + 1)) so that it cannot wind up while the loop is at rest (no excitation).
``OutputLayerNLMS`` -- normalised least-mean-squares on a batch (M samples):
    theta += eta Phi' E / (eps + sum_k |phi_k|^2),  E = Y - Phi theta   (M, no)
    which for 0 < eta < 2 does not increase the batch's squared error of a single sample and is
    independent of the size of phi (no learning-rate tuning to the features' scale).

Both feed each sample once (recursive estimators): give them only the newest window's samples.

API
    upd = OutputLayerRLS(net, forgetting=1.0, p0=100.0)      # net: a bound DefectNetwork
    upd.step((I, T)) -> E before the step (net.loss), updates net.params in place
    OutputLayerNLMS(net, eta=0.5).step((I, T))
"""
from __future__ import annotations

import numpy as np


def features(net, I: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
    """Output-layer regressors phi = [sigma(V' i_n + a); i_n if net.linear; 1] of inputs
    I (M, ni) -> (M, n_theta) with n_theta = Nh (+ ni) + 1; for an anchored network
    [sigma(V' i_n + a) - sigma(a); i_n if linear] (no constant: d = 0 at the input offset)."""
    p = net.params if p is None else p
    nh, ni, no = net.hidden, net.n_inputs, net.n_outputs
    o = nh * no
    V = p[o:o + ni * nh].reshape(ni, nh, order="F")
    a = p[o + ni * nh:o + ni * nh + nh]
    i_n = (np.atleast_2d(I) - net.input_offset) / net.input_scale
    h = 1.0 / (1.0 + np.exp(-(i_n @ V + a)))
    if net.anchored:
        h = h - 1.0 / (1.0 + np.exp(-a))
    cols = [h, i_n] if net.linear else [h]
    if not net.anchored:
        cols.append(np.ones((h.shape[0], 1)))
    return np.hstack(cols)


def _linear_slice(net) -> slice:
    """Where vec L sits in net.params (empty when the network has no linear term)."""
    nh, ni, no = net.hidden, net.n_inputs, net.n_outputs
    o = nh * no + ni * nh + nh
    return slice(o, o + (ni * no if net.linear else 0))


def output_layer(net) -> np.ndarray:
    """theta = [W; L; b] (n_theta, no) of the network's current parameters (L only when
    net.linear, b only when not net.anchored)."""
    nh, ni, no = net.hidden, net.n_inputs, net.n_outputs
    W = net.params[:nh * no].reshape(nh, no, order="F")
    L = net.params[_linear_slice(net)].reshape(ni if net.linear else 0, no, order="F")
    b = net.params[-no:][None, :][:0 if net.anchored else 1]
    return np.vstack([W, L, b])


def set_output_layer(net, theta: np.ndarray) -> None:
    """Write theta = [W; b] (Nh + 1, no) into net.params (V and a untouched)."""
    nh, no = net.hidden, net.n_outputs
    p = net.params.copy()
    p[:nh * no] = theta[:nh].ravel(order="F")
    nl = net.n_inputs if net.linear else 0
    p[_linear_slice(net)] = theta[nh:nh + nl].ravel(order="F")
    if not net.anchored:
        p[-no:] = theta[nh + nl]
    net.params = p


def _targets(net, samples):
    I, T = (np.atleast_2d(np.asarray(s, float)) for s in samples)
    if I.shape[0] == 0 or not (np.all(np.isfinite(I)) and np.all(np.isfinite(T))):
        return None
    if net.defect_bound is not None:   # fit the pre-bound output: y = atanh(T / bound) bound
        r = np.clip(T / net.defect_bound, -0.999, 0.999)
        T = np.arctanh(r) * net.defect_bound
    return I, T / net.output_scale


class OutputLayerRLS:
    """Recursive least squares on the output layer (see the module docstring).

    forgetting: lam in (0, 1] (1: none).  p0: initial covariance P = p0 I (1/p0: the ridge
    weight of the prior theta = 0), > 0.
    """

    def __init__(self, net, forgetting: float = 1.0, p0: float = 100.0):
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f"RLS forgetting factor must be in (0, 1], got {forgetting}")
        if not p0 > 0.0:
            raise ValueError(f"RLS p0 must be > 0, got {p0}")
        self.net, self.lam, self.p0 = net, float(forgetting), float(p0)
        n = net.hidden + (0 if net.anchored else 1) + (net.n_inputs if net.linear else 0)
        self.P = self.p0 * np.eye(n)
        self.trace_cap = self.p0 * n

    def step(self, samples) -> float:
        """Feed the samples (I (M, ni), T (M, no)) one by one; E before the update (nan when
        the samples are empty or not finite, then nothing changes)."""
        data = _targets(self.net, samples)
        if data is None:
            return float("nan")
        e0 = self.net.loss(samples)
        I, Y = data
        theta = output_layer(self.net)
        P = self.P
        for phi, y in zip(features(self.net, I), Y):
            Pphi = P @ phi
            g = Pphi / (self.lam + phi @ Pphi)
            theta = theta + np.outer(g, y - phi @ theta)
            P = (P - np.outer(g, Pphi)) / self.lam
            P = 0.5 * (P + P.T)
            tr = np.trace(P)
            if tr > self.trace_cap:
                P *= self.trace_cap / tr
        if np.all(np.isfinite(theta)) and np.all(np.isfinite(P)):
            self.P = P
            set_output_layer(self.net, theta)
        self.net.loss_history.append(e0)
        return e0


class OutputLayerNLMS:
    """Normalised LMS on the output layer (see the module docstring); eta in (0, 2)."""

    def __init__(self, net, eta: float = 0.5, eps: float = 1e-6):
        if not 0.0 < eta < 2.0:
            raise ValueError(f"NLMS step must be in (0, 2), got {eta}")
        self.net, self.eta, self.eps = net, float(eta), float(eps)

    def step(self, samples) -> float:
        """One normalised step on the batch; E before it (nan for empty / non-finite data)."""
        data = _targets(self.net, samples)
        if data is None:
            return float("nan")
        e0 = self.net.loss(samples)
        I, Y = data
        Phi = features(self.net, I)
        theta = output_layer(self.net)
        E = Y - Phi @ theta
        theta = theta + self.eta * Phi.T @ E / (self.eps + float(np.sum(Phi * Phi)))
        if np.all(np.isfinite(theta)):
            set_output_layer(self.net, theta)
        self.net.loss_history.append(e0)
        return e0


def output_layer_update(net, kind: str, *, forgetting: float = 1.0, p0: float = 100.0,
                        eta: float = 0.5, where: str = "defect_update"):
    """The updater of ``kind`` ("rls", "nlms") for ``net``, or None for "paper" (the network's
    own train_step).  ValueError naming ``where`` for a bad setting."""
    try:
        if kind == "paper":
            return None
        if kind == "rls":
            return OutputLayerRLS(net, forgetting=forgetting, p0=p0)
        if kind == "nlms":
            return OutputLayerNLMS(net, eta=eta)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    raise ValueError(f"{where}: defect_update must be 'paper', 'rls' or 'nlms', got {kind!r}")
