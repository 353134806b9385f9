"""The arm seen: a live 3-D view of a run and recordings on a timeline, with Rerun.

``scene`` turns one cycle record (what the loop records, live or from a ``--record`` file) into
what is drawn: segments, target and achieved hand frames, the elbow's swivel circle, the limit
margins; ``rerun_view`` logs it to a Rerun recording stream (a viewer, a ``.rrd`` file or both);
``command`` is ``armik view`` and the ``--view`` / ``--save`` options of ``demo`` and ``teleop``.
Rerun (``rerun-sdk``) is the optional extra ``view``; without it these commands say so in one line.
"""
