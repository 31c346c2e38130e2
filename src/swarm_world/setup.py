from glob import glob

from setuptools import find_packages, setup

PACKAGE = "swarm_world"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/params", glob("params/*.yaml")),
        (f"share/{PACKAGE}/scenarios", glob("scenarios/*.yaml")),
    ],
    install_requires=["numpy", "scipy", "shapely", "mcap", "zstandard", "PyYAML", "swarm_msgs_py"],
    zip_safe=True,
    maintainer="swarm maintainers",
    maintainer_email="maintainers@example.com",
    description="The swarm world node: kinematics, geometry, sensing, lockstep, recording.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": [
        "world = swarm_world.world_node:main",
        "discovery_server = swarm_world.discovery_server:main",
    ]},
)
