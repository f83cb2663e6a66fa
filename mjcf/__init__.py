"""auv-mj's MJCF models (installed as the package ``auv_mj.mjcf``; see ``auv_mj/assets.py``)."""
