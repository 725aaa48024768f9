"""The physics of the e-puck robots: their numbers and sensor models, the pymunk arena, the
drive controller and the sensors (pymunk and numpy only; the simulation that uses them is
:mod:`cellular_ants_env.sim_physics`)."""
