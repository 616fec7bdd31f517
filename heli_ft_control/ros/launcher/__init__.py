"""The launcher: plan a run, start a graph's processes on one domain, watch the run, stop them in order.

- ``plan``: a run's :class:`RunPlan` (parameters, peers, live feed, expected steps), its file written once;
- ``processes``: one graph's node processes (start, signal, stop, logs);
- ``graph``: a graph's processes and the launcher's own participant on its domain, stopped together;
- ``shm``: Fast DDS shared-memory files left by killed processes (attributed by PID, removed);
- ``watcher``: the status watcher, a peer of the start-up handshake that follows /heli/status;
- ``external``: a user's process in place of a built-in node, and the explanation of its failures;
- ``run``: ``run_graph``, one run from start to a closed bag, and its :class:`RunOutcome`;
- ``batch``: a batch of runs (its folder, a fresh domain per run, stop requests, its bags checked);
- ``observer_eval``: ``replay --observer-eval``'s graph (one observer node fed a bag) and its new bag.

``sil`` (one graph per controller), ``replay --observer-eval`` and the tests use it; nothing
here parses arguments or prints tables (the CLIs print what it reports). The protocol the processes
follow: docs/GRAPH.md.
"""
