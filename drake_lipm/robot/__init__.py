"""Robots: a URDF plus a sidecar, anywhere on disk.

The sidecar schema and loading (:mod:`.description`), the model plant, and the legs' kinematic and
momentum models (:mod:`.momentum`, :mod:`.centroidal`, :mod:`.reach`).
"""
