"""Pure math of decentralized impedance control (Doyon, Hayward, Pelletier 1994).

No I/O, no clocks, no simulator: functions of arrays returning arrays.

Each module is imported where it is used (``from coupler.impedance import joint_impedance``): the package
imports nothing, so a process that needs only the path shapes does not load Pinocchio.
"""
