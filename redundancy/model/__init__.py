"""The robot model: loading a URDF (``robot``, from the sources of ``robot_sources``), reducing
it to the chain that carries the frame and checking it (``chain``, ``urdf_checks``), generating
planar arms, the rigid-body terms from Pinocchio (H, c, g, J, Jd), joint limits, the
integrators, the compiled kinematics and task command, and the forward-kinematics cross-check."""
