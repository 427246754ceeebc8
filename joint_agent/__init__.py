"""One process per joint: local PD loop, decoupler row, inner torque loop."""
