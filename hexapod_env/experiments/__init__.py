"""Experiments on the walker and controllers: the paper's campaign (Tables 3–4, Figs. 4–20),
kinematic replay, standing studies, and the local / Ray job runners they share with
:mod:`hexapod_env.rl`. Nothing below this package imports it."""
