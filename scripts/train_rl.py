"""The RL training example, installed as ``python -m auv_mj.envs.train_rl`` (this file runs it from a checkout)."""

import sys

from auv_mj.envs.train_rl import main

if __name__ == "__main__":
    sys.exit(main())
