"""Adaptive defect network: the reduced model's learned correction (Bottasso et al. 2006, Eqs. 3-8).

The reference model  xdot = f(x, u, w)  (a ``cosim.models.reduced.ReducedModel``) is augmented by a
single-hidden-layer sigmoid network acting on the rates of the states listed in ``defect_states``
(for mechanical systems: the velocity rows, i.e. accelerations):

    xdot[D] = f(x, u, w)[D] + d_p(i; p_m),     d_p = s_out * (W' sigma(V' i_n + a) + b)      (Eq. 5)

optionally with a linear term beside the hidden layer (``linear=True``, a "functional-link"
network: Pao, Adaptive Pattern Recognition and Neural Networks, 1989, ch. 8):

    d_p = s_out * (W' sigma(V' i_n + a) + L' i_n + b)

so that a defect linear in (xdot[X], x, u) -- a missing spring, a wrong mass or actuator gain
about the operating point -- is in the output layer's span exactly, not only approximately by
Nh sigmoids.  L starts at zero (before learning the model is the reference model).

``anchored=True`` makes the defect vanish at the network's input offset i_0 (the operating point
the reference model was made at):  d_p = s_out (W' (sigma(V' i_n + a) - sigma(a)) + L' i_n), no
b.  The network then learns only a state- and input-dependent defect; a constant one (a bias) is
left to a disturbance observer (issue 24: "slow bias there, state-dependent defect in the
network").  Without it, a bias fitted to transient data where the defect correlates with the
state moves the regulator's steady state (a nonzero force held at the upright pendulum).

    i   = (xdot[X], x, u)        network inputs; X = ``xdot_inputs`` (default: the states NOT in
                                 ``defect_states``, whose rates are kinematic and known exactly)
    i_n = (i - input_offset) / input_scale                      (normalised inputs)
    d   = bound * tanh(d_p / bound)  when ``defect_bound`` is set (smooth bound on the defect).

Parameters p_m = (vec W [Nh x no], vec V [ni x Nh], a [Nh], vec L [ni x no] when linear, b [no])
(column-major vec), one flat numpy vector.  W and b start at zero, so before any learning the augmented model is exactly the
reference model; V starts random (``seed``) with N(0, 1/ni) entries, a at zero.

Which xdot enters i: in training, the plant's *measured* rates (``der_<state>`` outputs of the
FMU).  Inside the NLP, ``cosim.controllers.mpc.transcription`` feeds the implicit mid-point difference
(x_{k+1} - x_k)/dt.  With the default ``xdot_inputs`` these are rates of kinematic rows, where the
mid-point difference equals the reference-model rate at the mid-point exactly, so training and
prediction see the same quantity.  Putting the rates of the defect rows themselves into i (Eq. 5
literally: ``xdot_inputs = all states``) is allowed, but then the learned model is implicit in
xdot and can become ill-posed (d ~ xdot - f makes the model an identity); use with care.
The explicit ``augment()`` Function feeds the reference-model rate f(x, u, w) instead.

Training (Eqs. 6-8): for samples (x~, xdot~, u) of the last steering window(s) the target is
T = xdot~[D] - f(x~, u, w)[D] and  E = mean_k ||(T_k - d(i_k; p_m)) / s_out||^2 ; one
steepest-descent step  p_m <- p_m - eta * dE/dp_m  (gradient by CasADi AD, norm clipped to
``clip``; a step that makes E non-finite is rejected).

API
    net = DefectNetwork.for_model(model, defect_states=("v", "omega1"), hidden=8, ...)
    f_aug = net.augment(model, defect_states)      # casadi Function (x, u, w, p_m) -> xdot
    net.expr(i_sym, p_sym) -> d (no,)               # symbolic, any SX/MX
    net.defect(xdot, x, u, p_sym)                  # symbolic, builds i from (xdot, x, u)
    net.predict(I) -> (M, no)                       # numeric, I: (M, ni) or (ni,)
    net.params                                      # current p_m, flat numpy (n_params,)
    net.samples(X, Xdot, U, W) -> (I, T)            # training pairs from measured data
    net.train_step((I, T)) -> E before the step
"""
from __future__ import annotations

from typing import Sequence

import casadi as ca
import numpy as np

from cosim.models.arrays import vector


def _sigmoid(z):
    return 1.0 / (1.0 + ca.exp(-z))


class DefectNetwork:
    """Single-hidden-layer sigmoid network d_p = s_out (W' sigma(V' i_n + a) + b), Eq. 5.

    n_inputs, n_outputs: sizes of i and d.  hidden: Nh.  seed: for V.  input_scale/offset:
    (n_inputs,) normalisation of i.  output_scale: (n_outputs,) scale of d (units of xdot rows).
    learning_rate: eta of Eq. 8 (on the normalised loss).  clip: max gradient norm (None: off).
    defect_bound: (n_outputs,) or scalar bound on |d| (smooth tanh saturation; None: off).
    linear: add the linear term L' i_n beside the hidden layer (L: ni x no, starts at zero).
    anchored: d = 0 at i = input_offset (no bias b; the hidden layer's value there subtracted).
    """

    def __init__(self, n_inputs: int, n_outputs: int, hidden: int = 8, seed: int = 0,
                 input_scale=None, output_scale=None, learning_rate: float = 0.05,
                 clip: float | None = 10.0, defect_bound=None, input_offset=None,
                 linear: bool = False, anchored: bool = False):
        self.n_inputs, self.n_outputs, self.hidden = int(n_inputs), int(n_outputs), int(hidden)
        self.linear = bool(linear)
        self.anchored = bool(anchored)
        self.input_scale = vector(input_scale, n_inputs, "input_scale", 1.0)
        self.input_offset = vector(input_offset, n_inputs, "input_offset", 0.0)
        self.output_scale = vector(output_scale, n_outputs, "output_scale", 1.0)
        if np.any(self.input_scale <= 0) or np.any(self.output_scale <= 0):
            raise ValueError("input_scale and output_scale must be positive")
        self.defect_bound = None if defect_bound is None else vector(defect_bound, n_outputs, "defect_bound", 0.0)
        self.learning_rate = float(learning_rate)
        self.clip = None if clip is None else float(clip)
        rng = np.random.default_rng(seed)
        nh, ni, no = self.hidden, self.n_inputs, self.n_outputs
        W = np.zeros((nh, no))
        V = rng.normal(0.0, 1.0 / np.sqrt(max(ni, 1)), size=(ni, nh))
        a = np.zeros(nh)
        b = np.zeros(no)
        L = np.zeros(ni * no if self.linear else 0)
        self.params = np.concatenate([W.ravel(order="F"), V.ravel(order="F"), a, L, b])
        # bound to a model by augment() / for_model()
        self.defect_idx: tuple[int, ...] | None = None
        self.xdot_idx: tuple[int, ...] | None = None
        self._f_ref: ca.Function | None = None
        self._nx = self._nu = self._nw = None
        # compiled numeric helpers
        i = ca.SX.sym("i", ni)
        p = ca.SX.sym("p", self.n_params)
        t = ca.SX.sym("t", no)
        d = self.expr(i, p)
        self._d_fun = ca.Function("defect", [i, p], [d])
        e = ca.sumsqr((t - d) / ca.DM(self.output_scale))
        self._e_fun = ca.Function("defect_err", [i, t, p], [e, ca.gradient(e, p)])
        self._batch_cache: dict[int, tuple[ca.Function, ca.Function]] = {}
        self._ref_maps: dict[int, ca.Function] = {}
        self.loss_history: list[float] = []

    # --- sizes / layout --------------------------------------------------------------------
    @property
    def n_params(self) -> int:
        nh, ni, no = self.hidden, self.n_inputs, self.n_outputs
        return nh * no + ni * nh + nh + (ni * no if self.linear else 0) + no

    def unpack(self, p):
        """(W [Nh x no], V [ni x Nh], a [Nh], L [ni x no] or None, b [no]) from a flat p
        (numpy or CasADi)."""
        nh, ni, no = self.hidden, self.n_inputs, self.n_outputs
        o = 0
        W = ca.reshape(p[o:o + nh * no], nh, no); o += nh * no
        V = ca.reshape(p[o:o + ni * nh], ni, nh); o += ni * nh
        a = p[o:o + nh]; o += nh
        L = None
        if self.linear:
            L = ca.reshape(p[o:o + ni * no], ni, no); o += ni * no
        b = p[o:o + no]
        return W, V, a, L, b

    # --- the network ---------------------------------------------------------------------
    def expr(self, i_sym, p_sym):
        """Symbolic defect d (n_outputs x 1) for inputs i_sym (n_inputs) and parameters p_sym."""
        W, V, a, L, b = self.unpack(p_sym)
        i_n = (i_sym - ca.DM(self.input_offset)) / ca.DM(self.input_scale)
        h = _sigmoid(ca.mtimes(V.T, i_n) + a)
        if self.anchored:
            h, b = h - _sigmoid(a), 0
        lin = 0 if L is None else ca.mtimes(L.T, i_n)
        d = (ca.mtimes(W.T, h) + lin + b) * ca.DM(self.output_scale)
        if self.defect_bound is not None:
            bnd = ca.DM(self.defect_bound)
            d = ca.tanh(d / bnd) * bnd
        return d

    def predict(self, I, p=None) -> np.ndarray:
        """Numeric defect for inputs I, shape (M, ni) -> (M, no), or (ni,) -> (no,)."""
        I = np.asarray(I, float)
        p = self.params if p is None else np.asarray(p, float)
        if I.ndim == 1:
            return np.array(self._d_fun(I, p)).reshape(-1)
        fm = self._batch(I.shape[0])[0]
        return np.array(fm(I.T, p)).T

    # --- binding to a reduced model ---------------------------------------------------------
    @classmethod
    def for_model(cls, model, defect_states: Sequence[str] | None = None,
                  xdot_inputs: Sequence[str] | None = None, hidden: int = 8, seed: int = 0,
                  learning_rate: float = 0.05, clip: float | None = 10.0,
                  input_scale=None, output_scale=None, defect_bound=None,
                  rate_scale: float = 10.0, linear: bool = False,
                  anchored: bool = False, input_offset=None) -> "DefectNetwork":
        """A network sized and scaled for ``model`` (a ReducedModel) and bound to it.

        defect_states: state names whose rates get a defect (default: all).  xdot_inputs: state
        names whose rates enter i (default: the states not in defect_states).  input_scale
        default: rates rate_scale * x_scale (1/s), states x_scale, controls u_scale;
        output_scale default: rate_scale * x_scale of the defect rows.
        """
        d_idx, x_idx = _indices(model, defect_states, xdot_inputs)
        ni = len(x_idx) + model.nx + model.nu
        if input_scale is None:
            input_scale = np.concatenate([rate_scale * model.x_scale[list(x_idx)],
                                          model.x_scale, model.u_scale])
        if output_scale is None:
            output_scale = rate_scale * model.x_scale[list(d_idx)]
        net = cls(ni, len(d_idx), hidden=hidden, seed=seed, input_scale=input_scale,
                  output_scale=output_scale, learning_rate=learning_rate, clip=clip,
                  defect_bound=defect_bound, linear=linear, anchored=anchored,
                  input_offset=input_offset)
        net._bind(model, d_idx, x_idx)
        return net

    def _bind(self, model, d_idx, x_idx):
        ni = len(x_idx) + model.nx + model.nu
        if ni != self.n_inputs or len(d_idx) != self.n_outputs:
            raise ValueError(
                f"network sizes ({self.n_inputs} inputs, {self.n_outputs} outputs) do not fit "
                f"model '{model.name}' with {len(d_idx)} defect states and {ni} inputs")
        self.defect_idx, self.xdot_idx = tuple(d_idx), tuple(x_idx)
        self._f_ref = model.f
        self._ref_maps = {}
        self._nx, self._nu, self._nw = model.nx, model.nu, model.nw

    def augment(self, model, defect_states: Sequence[str] | None = None,
                xdot_inputs: Sequence[str] | None = None) -> ca.Function:
        """Bind to ``model`` and return f_aug: casadi Function (x, u, w, p_m) -> xdot.

        The xdot entries of i are the reference-model rates f(x, u, w) (explicit form).  With
        p_m = zeros in W and b, f_aug equals model.f exactly.
        """
        if self.defect_idx is None or defect_states is not None or xdot_inputs is not None:
            self._bind(model, *_indices(model, defect_states, xdot_inputs))
        x = ca.SX.sym("x", model.nx)
        u = ca.SX.sym("u", model.nu)
        w = ca.SX.sym("w", model.nw)
        p = ca.SX.sym("p_m", self.n_params)
        f0 = model.f(x, u, w)
        xdot = f0 + self.defect_full(f0, x, u, p)
        return ca.Function(f"{model.name}_aug", [x, u, w, p], [xdot],
                           ["x", "u", "w", "p_m"], ["xdot"])

    def inputs(self, xdot, x, u):
        """Network input vector i = (xdot[X], x, u) (symbolic or numeric column)."""
        return ca.vertcat(xdot[list(self.xdot_idx)], x, u) if self.xdot_idx else ca.vertcat(x, u)

    def defect(self, xdot, x, u, p):
        """Symbolic defect on the defect rows (n_outputs,)."""
        self._require_bound()
        return self.expr(self.inputs(xdot, x, u), p)

    def defect_full(self, xdot, x, u, p):
        """Symbolic defect scattered into a full state-rate vector (nx,), zeros elsewhere."""
        d = self.defect(xdot, x, u, p)
        rows = [ca.SX(1, 1) if not isinstance(d, ca.MX) else ca.MX(1, 1)] * self._nx
        for j, r in enumerate(self.defect_idx):
            rows[r] = d[j]
        return ca.vertcat(*rows)

    # --- training (Eqs. 6-8) ----------------------------------------------------------------
    def samples(self, X, Xdot, U, W=None):
        """Training pairs from plant data: X, Xdot (M, nx), U (M, nu), W (M, nw) or None.

        Returns I (M, ni) and targets T = Xdot[:, D] - f(X, U, W)[:, D]  (M, no)."""
        self._require_bound()
        X = np.atleast_2d(np.asarray(X, float))
        Xdot = np.atleast_2d(np.asarray(Xdot, float))
        U = np.atleast_2d(np.asarray(U, float))
        M = X.shape[0]
        W = np.zeros((M, self._nw)) if W is None or self._nw == 0 else np.atleast_2d(W)
        if M not in self._ref_maps:  # one mapped Function per batch size, built once
            self._ref_maps[M] = self._f_ref.map(M)
        f0 = np.array(self._ref_maps[M](X.T, U.T, W.T)).T.reshape(M, self._nx)
        xi = list(self.xdot_idx)
        I = np.hstack([Xdot[:, xi], X, U])
        T = Xdot[:, list(self.defect_idx)] - f0[:, list(self.defect_idx)]
        return I, T

    def loss(self, samples, p=None) -> float:
        """E of Eq. 6, averaged over samples and normalised by output_scale."""
        I, T = samples
        p = self.params if p is None else p
        return float(self._batch(len(I))[1](I.T, T.T, p)[0])

    def gradient(self, samples, p=None) -> np.ndarray:
        """dE/dp_m (n_params,) by CasADi AD."""
        I, T = samples
        p = self.params if p is None else p
        return np.array(self._batch(len(I))[1](I.T, T.T, p)[1]).reshape(-1)

    def train_step(self, samples, iterations: int = 1) -> float:
        """Eqs. 7-8: p_m <- p_m - eta dE/dp_m (clipped), ``iterations`` times on the same
        window of samples (I (M, ni), T (M, no)).  Returns E before the step (recorded in
        loss_history).  Non-finite data or a step that makes E non-finite is skipped."""
        I, T = (np.atleast_2d(np.asarray(s, float)) for s in samples)
        if I.shape[0] == 0 or not (np.all(np.isfinite(I)) and np.all(np.isfinite(T))):
            return float("nan")
        fb = self._batch(I.shape[0])[1]
        e0 = None
        for _ in range(int(iterations)):
            e, g = fb(I.T, T.T, self.params)
            e = float(e)
            g = np.array(g).reshape(-1)
            e0 = e if e0 is None else e0
            if not (np.isfinite(e) and np.all(np.isfinite(g))):
                break
            gn = np.linalg.norm(g)
            if self.clip is not None and gn > self.clip:
                g = g * (self.clip / gn)
            p_new = self.params - self.learning_rate * g
            if not np.isfinite(float(fb(I.T, T.T, p_new)[0])):
                break
            self.params = p_new
        self.loss_history.append(e0)
        return e0

    # --- helpers --------------------------------------------------------------------------
    def _batch(self, M: int):
        if M not in self._batch_cache:
            I = ca.SX.sym("I", self.n_inputs, M)
            T = ca.SX.sym("T", self.n_outputs, M)
            p = ca.SX.sym("p", self.n_params)
            dm = self._d_fun.map(M)
            D = dm(I, p)
            e = ca.sumsqr((T - D) / ca.repmat(ca.DM(self.output_scale), 1, M)) / M
            self._batch_cache[M] = (ca.Function("defect_batch", [I, p], [D]),
                                    ca.Function("defect_loss", [I, T, p], [e, ca.gradient(e, p)]))
        return self._batch_cache[M]

    def _require_bound(self):
        if self.defect_idx is None:
            raise RuntimeError("DefectNetwork is not bound to a model: call augment(model, ...) "
                               "or build it with DefectNetwork.for_model(model, ...)")


def _indices(model, defect_states, xdot_inputs):
    names = list(model.state_names)

    def idx(sel, what):
        out = []
        for s in sel:
            if s not in names:
                raise ValueError(f"{what}: '{s}' is not a state of model '{model.name}' "
                                 f"(states: {', '.join(names)})")
            out.append(names.index(s))
        return tuple(out)

    d_idx = tuple(range(model.nx)) if defect_states is None else idx(defect_states, "defect_states")
    if not d_idx:
        raise ValueError("defect_states is empty")
    if xdot_inputs is None:
        x_idx = tuple(k for k in range(model.nx) if k not in d_idx)
    else:
        x_idx = idx(xdot_inputs, "xdot_inputs")
    return d_idx, x_idx
