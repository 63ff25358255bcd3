"""The robot model: leg and joint names, Table 2's geometry and masses, the terrain plane, the
motors and gears, and loading the MJCF into MuJoCo (:mod:`~hexapod_env.model.robot`,
:mod:`~hexapod_env.model.motors`)."""
