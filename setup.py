"""One ament_python distribution providing four ROS 2 package names.

`ros2 run PKG EXE` looks for share/ament_index/resource_index/packages/PKG under
each prefix in AMENT_PREFIX_PATH and runs lib/PKG/EXE under that prefix, so for
every package name we install the empty marker, share/PKG/package.xml and the
executables in lib/PKG/ (as data_files: console_scripts can only land in one
folder).  The same files make `pip install .` into a venv a valid ROS prefix.
"""

from glob import glob
import os

from setuptools import find_packages, setup

DISTRIBUTION = "biped_neat"
ROS_PACKAGES = ("biped_sim", "neat_brain", "evolution_manager", "msg_config")


def read_readme() -> str:
    """README.md beside the real setup.py.

    `colcon build --symlink-install` runs a symlink to setup.py from
    build/biped_neat/, where no README.md is linked: resolve the link first, and
    build without a long description rather than fail if the file is missing.
    """
    for folder in (os.path.dirname(os.path.realpath(__file__)), os.getcwd()):
        path = os.path.join(folder, "README.md")
        if os.path.isfile(path):
            with open(path, encoding="utf-8") as handle:
                return handle.read()
    return ""


def ros_data_files():
    files = [
        ("share/ament_index/resource_index/packages",
         [f"resource/ament_index/{name}" for name in (DISTRIBUTION, *ROS_PACKAGES)]),
        (f"share/{DISTRIBUTION}", ["package.xml"]),
    ]
    for name in ROS_PACKAGES:
        files.append((f"share/{name}", [f"resource/manifests/{name}/package.xml"]))
        scripts = sorted(glob(f"scripts/{name}/*"))
        if scripts:
            files.append((f"lib/{name}", scripts))
    files.append(("share/biped_sim/launch", sorted(glob("launch/*.launch.py"))))
    files.append(("share/evolution_manager/config",
                  sorted(glob("evolution_manager/config/*.yaml"))))
    files.append(("share/biped_sim/config", sorted(glob("biped_sim/*.yaml"))))
    # each champion with its sim settings as a params file (walker.json, walker.params.yaml)
    files.append(("share/neat_brain/champions", sorted(glob("neat_brain/champions/*.json")
                                                       + glob("neat_brain/champions/*.yaml"))))
    files.append(("share/neat_brain/config", ["neat_brain/neat_default.yaml"]))
    return [(dest, srcs) for dest, srcs in files if srcs]


setup(
    name=DISTRIBUTION,
    version="0.1.0",
    description="Neuroevolved, muscle-driven 2D biped locomotion as a ROS 2 node graph",
    long_description=read_readme(),
    long_description_content_type="text/markdown",
    license="Apache-2.0",
    python_requires=">=3.10",
    packages=find_packages(include=[f"{name}*" for name in ROS_PACKAGES]),
    package_data={
        "biped_sim": ["*.yaml"],
        "evolution_manager": ["config/*.yaml"],
        "neat_brain": ["champions/*.json", "champions/*.yaml", "*.yaml"],
    },
    data_files=ros_data_files(),
    # rosbags: `deploy --bag` writes rosbag2 files with it (no ROS needed)
    install_requires=["numpy", "pyyaml", "pybullet", "matplotlib", "pillow", "rosbags"],
    extras_require={
        # rclpy and common_interfaces come from a ROS 2 Jazzy install under colcon;
        # in a plain venv they come from these PyPI wheels.
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces"],
        "test": ["pytest"],
        # evolve --backend dask: episodes on a Dask distributed cluster.
        "cluster": ["dask[distributed]"],
    },
    zip_safe=True,
)
