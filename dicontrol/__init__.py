"""dic: decentralized impedance control, one process per joint, over Eclipse Zenoh (the `dic` command line, the
bus, launching, experiments, studies and everything around the parts: plant, joint_agent, orchestrator, coupler)."""
