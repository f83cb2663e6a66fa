"""auv-mj: MuJoCo-backed simulator and control laboratory for underactuated AUVs following planar paths.

Importing the package registers the Gymnasium environment ``auv_mj/PathFollowing-v0`` (lazily: see
`auv_mj._registration`).
"""

from auv_mj import _registration

_registration.install()
