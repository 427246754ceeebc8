"""What `dic`'s exit codes mean: one code per outcome, for every command (docs/cli.md lists them from here)."""

from __future__ import annotations

DONE = 0  # done; where the command judges its result (an experiment, a soak, a study), it passed
FAILED = 1  # the system failed while it ran: a part exited on its own or did not stop cleanly (`dic up`)
REFUSED = 2  # refused, or could not run: bad input, a part that could not start, an arm that does not answer
MISSED = 3  # ran to the end, and its result missed its target or a check (the result files say which)
STOPPED = 130  # stopped by Ctrl-C or SIGTERM; everything it started was stopped, what it finished is kept

MEANINGS = {
    DONE: "done; where the command judges its result (an experiment, `dic soak`, `dic fuzz`, a study, the report), "
    "it passed",
    FAILED: "the system failed while it ran: a part exited on its own or did not stop cleanly (`dic up`)",
    REFUSED: "refused, or could not run: bad input, a part that could not start, an arm that does not answer; the "
    "message says why",
    MISSED: "ran to the end, and its result missed this project's target or one of its checks (an experiment, a "
    "soak, a fuzz campaign, a delay margin off the model, a point run over real processes that differs from its "
    "in-process run): its result files say which",
    STOPPED: "stopped by Ctrl-C or SIGTERM: everything it started was stopped, what it had finished is kept",
}
