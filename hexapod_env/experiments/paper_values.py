"""The paper's reported figures (Wang et al., IEEE Access 2019), for side-by-side reports."""

SPEEDS = (0.1, 0.2, 0.3, 0.4, 0.5)
"""Table 3 speeds [m/s]."""

TABLE3_POWER = {
    # (slope [deg], controller) -> average power [W] at SPEEDS
    (0.0, "torque"): (80.01, 159.3, 239.2, 315.2, 394.9),
    (0.0, "pinv"): (58.10, 115.4, 173.3, 227.1, 285.9),
    (0.0, "energy"): (54.09, 107.47, 161.55, 211.79, 265.73),
    (20.0, "torque"): (150.5, 300.2, 450.9, 597.2, 746.3),
    (20.0, "pinv"): (146.9, 292.9, 439.8, 581.6, 726.2),
    (20.0, "energy"): (140.7, 280.8, 421.8, 558.3, 698.2),
}
TABLE3_COT = {
    (0.0, "torque"): (0.232, 0.231, 0.232, 0.229, 0.229),
    (0.0, "pinv"): (0.169, 0.168, 0.168, 0.165, 0.166),
    (0.0, "energy"): (0.157, 0.156, 0.156, 0.153, 0.154),
    (20.0, "torque"): (0.437, 0.436, 0.436, 0.434, 0.433),
    (20.0, "pinv"): (0.426, 0.425, 0.426, 0.422, 0.421),
    (20.0, "energy"): (0.409, 0.408, 0.408, 0.405, 0.405),
}
TABLE4 = {
    # (terrain, controller) -> (average power [W], CoT); closed loop at ~0.133 m/s, slope 10°
    ("flat", "energy"): (367.1, 0.881),
    ("flat", "torque"): (405.3, 0.972),
    ("flat", "pinv"): (394.6, 0.947),
    ("slope", "energy"): (447.3, 1.073),
    ("slope", "torque"): (477.4, 1.145),
    ("slope", "pinv"): (468.6, 1.124),
}
FT_FN_NUMERICAL_FLAT = {
    # controller -> (LF, RH) average F_t/F_n, Fig. 6
    "pinv": (0.006, 0.003),
    "torque": (0.407, 0.410),
    "energy": (0.1043, 0.1126),
}
FT_FN_CLOSED_FLAT = {
    # Fig. 17
    "pinv": (0.106, 0.131),
    "energy": (0.149, 0.156),
    "torque": (0.369, 0.388),
}
FT_FN_CLOSED_SLOPE = {
    # Fig. 20 (10° slope): the text gives the three values of each leg "respectively" without
    # naming the order; this takes Fig. 17's (pseudo-inverse, energy, torque).
    "pinv": (0.221, 0.191),
    "energy": (0.262, 0.346),
    "torque": (0.300, 0.486),
}
FT_FN_NUMERICAL_SLOPE_RH_TORQUE = 0.610
"""Fig. 9 (20° slope, numerical): the only figure the text gives, torque optimisation, RH."""
SAVINGS_FIG10 = {0.0: 32.8, 20.0: 6.4}
"""Energy QP saving against torque optimisation [%] the text quotes for Fig. 10 (0° and 20°)."""
FIG22_SAVING = 5.72
"""Hardware: energy QP against position control [%] (Fig. 22)."""
