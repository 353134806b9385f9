"""The solver's fast path: the Wang loop and the swivel scan on plain numbers, compiled by numba.

Private: nothing outside ``armik.kinematics`` imports it. Each module is the scalar twin of the
numpy module of the same name one level up, so a reader finds a formula's two faces side by side:

=============  ====================================================================
``frames``     3-D maths on tuples (``kinematics.frames`` works on arrays)
``limits``     the joint-limit test on packed numbers (``kinematics.limits`` holds the model)
``swivel``     the feasibility test at one swivel angle, grid scan and arc-end bisection
``chain``      the arm as five numbers (``ChainState``) and its forward kinematics
``wang1999``   the behavioural loop's steps: Eq. 1–4, limit avoidance, the loop itself
``loop``       the entry point: ``run_loop`` runs that loop compiled, returns a ``LoopOutcome``
``prior``      a ``"human"`` stream's cycle in one call: the loop, then a step to the prior
``jit``        how the twins are compiled: ``@jitable`` helpers, cached ``CompiledKernel``
=============  ====================================================================

numba is a hard dependency: the loop runs compiled. ``ARMIK_JIT=0`` (or a numba that cannot
load) runs the very same functions as Python, 10–20× slower; tests hold the two to the same
answers (``tests/kinematics/test_fast_parity.py``).

The package imports nothing itself: ``kinematics.frames`` builds on ``_fast.frames``, so this
file must stay light. The entry point is ``armik.kinematics._fast.loop.run_loop``.
"""
