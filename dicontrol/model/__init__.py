"""The arms: a robot's specification and the catalogue, arm settings files and their cache, the
kinematic and dynamic model (Pinocchio), the MuJoCo model with its surfaces and contact, synthetic chains."""
