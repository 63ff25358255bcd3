"""Training (Stable-Baselines3, Ray Tune sweeps), evaluation against the QP baselines, tuned
constants and plots, and the ``hexapod-train`` / ``hexapod-evaluate`` command lines. Needs the
``train`` extra (``pip install "hexapod-env[train]"``)."""
