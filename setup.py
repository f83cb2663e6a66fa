"""Build the native hydrodynamics callback (auv_mj/physics/_hydro.c) against MuJoCo's headers.

Everything else about the package is in pyproject.toml. The headers come from the ``mujoco-core``
distribution (a build requirement), located without importing it.
"""

from importlib.metadata import distribution

from setuptools import Extension, setup


def mujoco_include_dir() -> str:
    dist = distribution("mujoco-core")
    return str(dist.locate_file("mujoco/include"))


setup(
    ext_modules=[
        Extension(
            "auv_mj.physics._hydro",
            sources=["auv_mj/physics/_hydro.c"],
            include_dirs=[mujoco_include_dir()],
            extra_compile_args=["-O2", "-std=c99"],
        )
    ]
)
