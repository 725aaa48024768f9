"""The physics backend: the paper's Webots experiment in 2-D, e-puck bodies in pymunk.

Everything of the backend lives here: the e-puck's numbers and sensor models (``epuck``), its
options (``config``), how a scenario becomes an arena (``embodiment``), the pymunk space
(``arena``), the drive controller (``drive``), the IR and ground sensors (``sensors``), the
frames (``render``) and the backend that steps the CA world through the bodies
(``backend.PhysicsBackend``). Importing this package loads no pymunk: ``backend`` and
``arena`` do.
"""
