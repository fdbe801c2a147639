"""Controllers that turn references into joint torques: the whole-body QP and a joint PD for standing."""
