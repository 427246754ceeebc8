# The arm the containers run: the options of `dic orchestrator` (see `dic orchestrator --help`),
# with dashes or underscores: robot, stiffness, damping, q0, mode, decoupler_rate, impair, ...
# After a change, run `dic manifests --config deploy/system.yaml --out deploy` (a robot with
# another number of joints needs another number of agent services).
robot: planar3r
mode: lockstep
