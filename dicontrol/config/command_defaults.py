"""The defaults of the commands' own parameters (a system's are SystemConfig's): one source for the code that
uses them and for the help of `dic` that shows them. Plain values only: importing this costs nothing."""

from __future__ import annotations

DECOUPLER_RATES_HZ = (50.0, 100.0, 200.0, 500.0, 1000.0)  # `dic experiment decoupler-rate --rates` [Hz]
MAX_DELAY_S = 0.3  # `dic experiment delay-margin --max-delay`: the largest link delay swept [s]
MARGIN_RUN_S = 6.0  # `dic experiment delay-margin --run-s`: simulated seconds each delay runs [s]
REALTIME_S = 20.0  # `dic experiment splits --realtime-s`: wall seconds of each real-time run [s]
FUZZ_MESSAGES = 100_000  # `dic fuzz --messages`
SOAK_MINUTES = 10.0  # `dic soak --minutes` [min]
SOAK_SAMPLE_S = 5.0  # `dic soak --sample-s`: between memory samples [s]
BENCH_STEPS = 5000  # `dic bench --steps`: lockstep steps timed
SWEEP_REPEATS = 3  # `dic bench --sweep --repeats`: runs per system
SWEEP_CHAIN_SIZES = (2, 4, 6, 8, 10, 12, 14)  # `dic bench --sweep`: the synthetic chains' numbers of joints
COST_CURVE_JOINTS = (2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 17, 20, 24, 28)  # `dic bench --cost-curve --joints`
COST_CURVE_S = 10.0  # `dic bench --cost-curve --seconds`: real time per point, for the arm and for its floor [s]
STATUS_INTERVAL_S = 1.0  # `dic status --interval`: between refreshes [s]
ROUTER_PORT = 7447  # Zenoh's port: the router's in containers, and `dic manifests --port` on the host
LIVE_PORT = 8765  # Foxglove's WebSocket port: `dic up --live` and `dic record --live` without a number
ROS_DOMAIN = 0  # `dic ros2-bridge --domain`, `dic up --ros2-domain`: ROS_DOMAIN_ID's own default
REPORT_OUT = "out/report"  # `dic report --out`
REPORT_VERIFIED = 3  # `dic report --verify-distributed`: experiments run again over real processes
STUDY_VERIFIED = 1  # `dic study --verify-distributed`: points run again over real processes
CERTS_DIR = "dic-certs"  # `dic up --certs`: the secure profile's folder
CONTACT_DEPTH_M = 0.005  # `dic experiment contact --depth`: the equilibrium behind the surface [m]
CONTACT_GAP_M = 0.005  # `dic experiment contact --gap`: the default wall's gap in front of the tip [m]
CONTACT_APPROACH_S = 1.0  # `dic experiment contact --approach`: the equilibrium's move into the surface [s]
HOLD_S = 10.0  # `dic experiment realtime-hold --duration`: wall seconds the arm is held [s]
HOLD_PUSHES = 2  # `dic experiment realtime-hold --pushes`
# `dic optimize-posture --max-condition`: the posture search stops where cond(J) exceeds this: near a singularity
# the joint gains J^T K J grow without bound (a panda posture at cond 130 would not settle in the experiment)
MAX_CONDITION = 50.0
LAG_S = 0.002  # `dic import-model --lag`: the imported torque actuators' first-order time constant [s]
