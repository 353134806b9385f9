"""The solver's fast path: the Wang loop and the swivel scan on plain numbers, compiled by numba.

Private: nothing outside ``armik.kinematics`` imports it (``tests/test_layers.py`` holds that).
Three modules are scalar twins of the numpy module of the same name one level up, so a reader
finds a formula's two faces side by side; the others are the loop's own:

=============  ====================================================================
``frames``     twin: 3-D maths on tuples (``kinematics.frames`` works on arrays)
``limits``     twin: the joint-limit test on packed numbers (``kinematics.limits`` holds the
               model and its parameters; each limit formula is written here only)
``swivel``     twin: the feasibility test at one swivel angle, grid scan and arc-end bisection
               (``kinematics.swivel`` holds the circle and its arcs)
``chain``      the arm as five numbers (``ChainState``) and its forward kinematics
``wang1999``   the behavioural loop's steps: Eq. 1–4, limit avoidance, the loop itself
``settings``   the loop's parameters packed as numbers (``LoopSettings``)
``loop``       the entry points: ``run_loop`` (one solve) and ``BoundLoop`` (a stream's, set up
               once), returning the loop's numbers (``LoopResult``) or a ``LoopOutcome``
``prior``      a ``"human"`` stream's cycle in one call, the loop then a step to the prior
               (``PRIOR_CYCLE``, driven by ``kinematics.prior_step``)
``anchor``     a ``"rules"``/``"optimization"`` stream's cycle in one call: the loop, and a
               step to the loop's answer from the stream's start (``ANCHORED_CYCLE``, driven
               by ``kinematics.anchor_step``)
``jit``        how they are compiled: ``@jitable`` helpers, cached ``CompiledKernel``
=============  ====================================================================

numba is a hard dependency: the loop runs compiled. ``ARMIK_JIT=0`` (or a numba that cannot
load) runs the very same functions as Python, 10–20× slower; tests hold the two to the same
answers (``tests/kinematics/test_jit.py``) and the twins to each other
(``tests/kinematics/test_fast_parity.py``).

The package imports nothing itself: ``kinematics.frames`` builds on ``_fast.frames``, so this
file must stay light.
"""
