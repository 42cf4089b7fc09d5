"""Rotorcraft physics: the longitudinal rigid-body reduced model with rotor speed
(``longitudinal``) and the plant's additions (ground effect, engine failure: ``plant``)."""
