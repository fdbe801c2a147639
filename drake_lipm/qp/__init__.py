"""QP plumbing shared by the MPC and the whole-body controller (persistent OSQP workspaces)."""
