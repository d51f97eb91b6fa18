"""ament_python package cormcts_ros (also pip-installable: ``pip install -e .[test]``).

ROS itself (rclpy, the message packages) is not in install_requires: on a real ROS
install it comes from apt (package.xml), here from the PyPI wheels in
requirements-ros.txt. Exact versions of everything live in constraints.txt.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "cormcts_ros"

setup(
    name=PACKAGE,
    version="0.4.5",
    description="COR-MCTS tactical maneuver planner for ROS 2 Jazzy",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*", "msg_adapters", "msg_adapters.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml"))),
        (f"share/{PACKAGE}/config/scenarios", sorted(glob("config/scenarios/*.yaml"))),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.py"))),
    ],
    python_requires=">=3.11",
    install_requires=[
        "numpy>=2.0,<2.6",
        "PyYAML>=6.0,<7",
    ],
    extras_require={
        "test": ["pytest>=9.0,<10", "hypothesis>=6.170,<7", "pytest-timeout>=2.4,<3"],
        # pyarrow 23: the libarrow libsumo 1.28 is built against (libsumo warns about any other)
        "eval": ["matplotlib>=3.11,<4", "tqdm>=4.70,<5", "pyarrow==23.0.1"],
        "sumo": ["eclipse-sumo==1.28.0", "libsumo==1.28.0", "sumolib==1.28.0"],
        "bag": ["rosbags>=0.11,<0.12", "mcap-ros2-support>=0.6,<0.7"],
        "fast": [
            "numba==0.68.1"
        ],  # the compiled backend (search.backend); the Python backend without it
        "sweep": ["ray==2.60.0"],  # eval --executor ray
        "map": ["lanelet2==1.2.3"],  # road.source map: Lanelet2 maps (cormcts_ros.maps)
        # eval --world commonroad (cormcts_ros.worlds.commonroad): the dependencies of
        # commonroad-io 2024.3 and commonroad-drivability-checker 2025.4.0, and lanelet2 (the
        # corridor builder). The two CommonRoad packages themselves are installed with
        # --no-deps from requirements-commonroad.txt: commonroad-io pins protobuf==3.20.2,
        # ray (sweep) needs >= 3.20.3, and we only use its XML reader/writer (no protobuf).
        "commonroad": [
            "commonroad-vehicle-models==3.0.2",
            "iso3166==3.0.0",
            "lxml==6.2.1",
            "networkx==3.6.1",
            "omegaconf==2.4.0",
            "Polygon3==3.0.9.1",
            "rtree==1.4.1",
            "scipy==1.17.1",
            "shapely==2.2.0",
            "lanelet2==1.2.3",
        ],
    },
    zip_safe=True,
    maintainer="cormcts_ros maintainers",
    maintainer_email="maintainers@cormcts-ros.example.org",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "planner_node = cormcts_ros.ros.planner_node:main",
            "planner_lifecycle_node = cormcts_ros.ros.planner_lifecycle_node:main",
            "fake_perception = cormcts_ros.ros.fake_perception:main",
            "cormcts_bench = cormcts_ros.tools.bench:main",
            "cormcts_bench_ros = cormcts_ros.tools.bench_ros:main",
            "cormcts_eval = cormcts_ros.tools.evaluate.cli:main",
            "cormcts_sumo_eval = cormcts_ros.tools.evaluate.cli:sumo_main",
            "sumo_bridge = cormcts_ros.ros.sumo_bridge:main",
            "cormcts_bag = cormcts_ros.tools.bags:main",
            "cormcts_soak_ros = cormcts_ros.tools.soak_ros:main",
            "cormcts = cormcts_ros.tools.cli:main",
        ],
    },
)
