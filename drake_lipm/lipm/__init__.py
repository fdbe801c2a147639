"""Pure numpy 3D-LIPM mathematics; nothing here builds a Drake system.

Dynamics and closed forms, orbital energies, the foot-placement law, footstep sequences with direction
control, Meltran V's lateral energy control, the ZMP-exact CoM, swing curves and the MPC's condensed QP.
"""
