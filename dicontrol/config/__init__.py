"""A system's configuration: SystemConfig and its validation, impairments, the environment variables that stand
for flags, and the commands' defaults (the resolver that fills a configuration's gains from its arm is the
orchestrator's, orchestrator/resolve.py: it schedules the gains with the orchestrator's own math)."""
