"""Non-linear model predictive control by direct transcription (Bottasso et al. 2006, Eqs. 1-8).

The problem apart from the solver, as CasADi's Opti and acados keep them:
- ``controller``      NMPCController and NMPCSettings: the co-simulation component;
- ``parts``           its injected pieces (reference schedule, measurement, fallback, actuation);
- ``transcription``   the NLP: implicit mid-point transcription of a ReducedModel;
- ``stage_problem``   the same NLP in explicit-stage form (for fatrop);
- ``solvers``         the one solver factory ``make_solver`` (ipopt, sqp, rti, fatrop);
- ``rti``             real-time iterations (Gauss-Newton SQP, condensing);
- ``jit``             CasADi code generation compiled and cached by content;
- ``weight_schedule``, ``network_gate``, ``sample_filter``: gain-scheduled weights, the defect
  network's validation gate, the low-pass filter of its training samples.
"""
