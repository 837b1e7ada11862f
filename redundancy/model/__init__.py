"""The robot model: loading a URDF, checking it, generating planar arms, the
rigid-body terms from Pinocchio (H, c, g, J, Jd), joint limits, and the
forward-kinematics cross-check."""
