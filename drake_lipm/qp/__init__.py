"""QP plumbing shared by the MPC and the whole-body controller: one problem form and its backends.

:mod:`.backends` solves lower <= C x <= upper (equalities first) densely (daqp, qpsolvers);
:mod:`.osqp_workspace` is the persistent, warm-started sparse OSQP workspace.
"""
