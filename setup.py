"""ament_python build script of hump_predictor (also used for the venv's editable install)."""

import glob

from setuptools import Extension, find_packages, setup

PACKAGE = "hump_predictor"

# The engine's compiled loops (hump_predictor/physics/kernels.py loads them with ctypes):
# plain C, no Python API.  No fused multiply-add and no reassociation, so that they give the
# numpy path's float32 results bit for bit; optional, so that a machine without a C compiler
# still installs the package and runs the numpy path.
KERNELS = Extension(
    PACKAGE + ".physics._kernels",
    sources=[PACKAGE + "/physics/_kernels.c"],
    extra_compile_args=["-O3", "-ffp-contract=off", "-fno-math-errno", "-fno-trapping-math"],
    optional=True,
)

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    ext_modules=[KERNELS],
    # the embedded yards (the default yard and the single route as a one-track yard)
    package_data={PACKAGE: ["physics/yards/*.yaml", "dashboard/static/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        # glob() gives [] while config/ is empty or absent; setuptools accepts that.
        ("share/" + PACKAGE + "/config", sorted(glob.glob("config/*.yaml"))),
    ],
    install_requires=["setuptools"],
    # The libraries rosdep has no key for (package.xml says so); requirements/dev.txt pins them.
    extras_require={
        "dashboard": ["starlette", "uvicorn", "websockets"],
        "fleet": ["dask", "distributed"],
        "test": ["playwright"],
    },
    zip_safe=False,  # ctypes loads the compiled loops from a file
    maintainer="hump_predictor maintainers",
    maintainer_email="maintainers@hump-predictor.invalid",
    description="Decision support for railway hump yards (ROS 2 Jazzy, rclpy)",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "hump-predictor = hump_predictor.cli.main:main",
            "hump_predictor_node = hump_predictor.ros.node:main",
        ],
    },
)
