"""The orchestrator: the Jacobian-derived gain rows of every joint (Pinocchio), rescheduled as the posture changes,
the `dic set` requests, the wrench estimate, and the configuration every part fetches (`dic orchestrator`)."""
