"""ament_python build of pipe_conveyor_monitor (colcon build, or pip for the .venv)."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "pipe_conveyor_monitor"


def files(pattern: str) -> list[str]:
    """Repository files matching ``pattern``, for data_files."""
    return sorted(str(path) for path in Path().glob(pattern))


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", files("config/*.yaml")),
        (f"share/{PACKAGE}/config/calibration", files("config/calibration/*.csv")),
        (f"share/{PACKAGE}/config/scenarios", files("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/msg_schemas", files("msg_schemas/*")),
    ],
    install_requires=[
        "setuptools",
        "numpy",
        "scipy",
        "PyYAML",
        "pymodbus",
        "npTDMS",
        "mcap",
        "zstandard",
        "rerun-sdk",
        "mcap-ros2-support",
        "matplotlib",
    ],
    zip_safe=True,
    maintainer="pipe_conveyor_monitor maintainers",
    maintainer_email="maintainers@pipe-conveyor-monitor.invalid",
    description="Lateral-force monitor for the vertical section of a pipe belt conveyor.",
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            f"{name} = {PACKAGE}.commands:{name}"
            for name in (
                "strain_sensor",
                "lateral_force_model",
                "plant_feed",
                "supervisor",
                "monitor",
                "calibrate",
                "review",
                "replay",
                "virtual_rig",
            )
        ],
    },
)
