"""Wind-turbine control application: baseline PI (``pi``), power-controlled NMPC (``nmpc``),
Bladed-style DISCON libraries and ROSCO (``discon``), wind inputs (``wind_inputs``) and the Cp/Ct
table identification with its ``cosim aero-tables`` verb (``aero_tables``)."""
