# Made by `dic manifests --config deploy/system.yaml --out deploy`; change deploy/system.yaml and run it again
# (tests/launch/test_container_manifests.py checks that the files here are current).
apiVersion: v1
kind: ConfigMap
metadata:
  name: dic-system
  labels:
    app.kubernetes.io/name: dic
    dic/role: config
data:
  connect: tcp/dic-router:7447
  system.yaml: |
    # The arm the containers run: the options of `dic orchestrator` (see `dic orchestrator --help`),
    # with dashes or underscores: robot, stiffness, damping, q0, mode, decoupler_rate, impair, ...
    # After a change, run `dic manifests --config deploy/system.yaml --out deploy` (a robot with
    # another number of joints needs another number of agent services).
    robot: planar3r
    mode: lockstep
