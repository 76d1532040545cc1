"""Packaging for real ROS 2 installs: manifests, dependencies, the launch file.

What is installed and how `ros2 run` finds and runs it (pip and colcon
prefixes, the executables themselves) is test_install.py's.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_top_level_manifest_is_format_3_ament_python():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.find("export/build_type").text == "ament_python"
    depends = {e.text for e in root.iter("exec_depend")}
    assert {"rclpy", "std_msgs", "sensor_msgs", "rosgraph_msgs", "std_srvs"} <= depends


def test_launch_file_starts_the_installed_names_with_the_genomes_sim_settings(monkeypatch):
    """No `launch` here: stub its modules, then check what the file would pass the sim."""
    import importlib.util
    import types
    source = (ROOT / "launch" / "walk.launch.py").read_text()
    assert 'package="biped_sim", executable="sim"' in source
    assert 'package="neat_brain", executable="brain"' in source
    for name in ("launch", "launch.actions", "launch.substitutions", "launch_ros",
                 "launch_ros.actions", "ament_index_python", "ament_index_python.packages"):
        stub = types.ModuleType(name)
        for attr in ("LaunchDescription", "DeclareLaunchArgument", "OpaqueFunction",
                     "LaunchConfiguration", "Node", "get_package_share_directory"):
            setattr(stub, attr, object)
        monkeypatch.setitem(sys.modules, name, stub)
    spec = importlib.util.spec_from_file_location("walk_launch",
                                                  ROOT / "launch" / "walk.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    params = module.sim_settings(ROOT / "neat_brain" / "champions" / "walker.json")
    from biped_sim.config import EpisodeConfig, InputsConfig, SimConfig
    from msg_config.ros import section_from_parameters
    sections = {prefix: section_from_parameters(cls, prefix, params)
                for prefix, cls in (("sim", SimConfig), ("episode", EpisodeConfig),
                                    ("inputs", InputsConfig))}
    from neat_brain.controller import BrainController
    from neat_brain.genome import load_genome
    champion = load_genome(ROOT / "neat_brain" / "champions" / "walker.json")
    # the sim sends the sensors; the brain adds what its frame computes (a phase clock)
    assert len(sections["inputs"].names()) == BrainController.from_genome(champion).sensor_inputs
    assert not any(name.startswith("fitness") for name in params)


def test_readme_documents_every_topic_and_service_with_its_type():
    from msg_config.interface import QOS_PROFILES, SERVICES, TOPICS
    readme = (ROOT / "README.md").read_text()
    rows = {line.split("|")[1].strip(" `").replace(" (service)", "").strip("`"): line
            for line in readme.splitlines() if line.startswith("| `")}
    for endpoint in list(TOPICS.values()) + list(SERVICES.values()):
        assert endpoint.name in rows, f"{endpoint.name} is not in the README's table"
        assert f"`{endpoint.type}`" in rows[endpoint.name], endpoint.name
        if endpoint.qos:
            spec = QOS_PROFILES[endpoint.qos]
            assert f"depth {spec.depth}" in rows[endpoint.name], endpoint.name


def test_the_cores_import_without_ros():
    """Each package's core is pure Python: it must import with rclpy unavailable."""
    cores = ["msg_config.config", "msg_config.interface", "biped_sim.episode", "biped_sim.render",
             "neat_brain.genome", "neat_brain.network", "neat_brain.controller",
             "neat_brain.population", "evolution_manager.biped_task",
             "evolution_manager.run_dir", "evolution_manager.workers", "evolution_manager.results",
             "evolution_manager.render"]
    script = ("import sys\nfor name in ('rclpy', 'std_msgs', 'sensor_msgs', 'rcl_interfaces'):\n"
              "    sys.modules[name] = None\n"
              + "".join(f"import {m}\n" for m in cores))
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                          text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert done.returncode == 0, done.stderr


# Each package and the packages its modules must never import, even lazily in a function.
FORBIDDEN_IMPORTS = {"biped_sim": {"neat_brain", "evolution_manager"},
                     "neat_brain": {"biped_sim", "evolution_manager"}}


def imported_packages(path: Path, top_level_only: bool = False) -> set[str]:
    """Top-level package of every import statement in a module, wherever it stands.

    ``top_level_only``: only the imports at the module's top level (not in a function).
    """
    import ast
    found = set()
    tree = ast.parse(path.read_text(), str(path))
    for node in (tree.body if top_level_only else ast.walk(tree)):
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            found.add(node.module.split(".")[0])
    return found


def test_sim_and_brain_packages_import_neither_each_other_nor_the_manager():
    """msg_config <- biped_sim and msg_config <- neat_brain; only the manager uses both."""
    wrong = [f"{path.relative_to(ROOT)} imports {package}"
             for owner, forbidden in FORBIDDEN_IMPORTS.items()
             for path in sorted((ROOT / owner).rglob("*.py"))
             for package in sorted(imported_packages(path) & forbidden)]
    assert not wrong, wrong


# ------------------------------------------------------------------ dependencies

OWN_PACKAGES = ("biped_sim", "neat_brain", "evolution_manager", "msg_config")
# The rosdep key of each third-party module (top-level name) the installed code imports.
ROS_MODULES = ("rclpy", "rcl_interfaces", "builtin_interfaces", "std_msgs", "sensor_msgs",
               "geometry_msgs", "diagnostic_msgs", "rosgraph_msgs", "std_srvs",
               "visualization_msgs", "ament_index_python", "launch", "launch_ros")
ROSDEP_KEYS = {**{name: name for name in ROS_MODULES},
               "numpy": "python3-numpy", "yaml": "python3-yaml", "PIL": "python3-pil",
               "matplotlib": "python3-matplotlib", "pybullet": "python3-pybullet-pip",
               "rosbags": "python3-rosbags-pip"}
# ... and its PyPI distribution, for `pip install .` (the ROS ones come with the "ros" extra).
PIP_NAMES = {"numpy": "numpy", "yaml": "pyyaml", "PIL": "pillow", "matplotlib": "matplotlib",
             "pybullet": "pybullet", "rosbags": "rosbags"}
# Optional: imported only inside a function, for one feature, and installed with a setup.py
# extra (module -> (extra, PyPI requirement)); package.xml cannot say "optional", so it
# does not name them, and the code says which extra to install when one is missing.
OPTIONAL_IMPORTS = {"distributed": ("cluster", "dask[distributed]")}


def installed_sources():
    """(ROS package that installs it, path) for every Python file installed."""
    for package in OWN_PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            yield package, path
        for path in sorted((ROOT / "scripts" / package).glob("*")):   # lib/<package>/<exe>
            yield package, path
    for path in sorted((ROOT / "launch").glob("*.py")):   # share/biped_sim/launch
        yield "biped_sim", path


def packages_named(path: Path) -> set[str]:
    """ROS packages a file uses by name: Node(package=...), get_package_share_directory(...)."""
    import ast
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if not isinstance(node, ast.Call):
            continue
        args = [k.value for k in node.keywords if k.arg == "package"]
        function = getattr(node.func, "id", getattr(node.func, "attr", ""))
        if function == "get_package_share_directory":
            args += node.args[:1]
        found.update(a.value for a in args if isinstance(a, ast.Constant))
    return found


@functools.lru_cache(maxsize=1)
def required_dependencies() -> tuple[dict[str, dict[str, set[str]]], list[str]]:
    """{package: {dependency key: files needing it}}, and the imports no key is known for."""
    from msg_config.interface import SERVICES, TOPICS
    needs = {package: {} for package in OWN_PACKAGES}
    unknown = []
    for package, path in installed_sources():
        name = str(path.relative_to(ROOT))
        for module in imported_packages(path) | packages_named(path):
            if module in sys.stdlib_module_names or module == package \
                    or module in OPTIONAL_IMPORTS:
                continue
            key = module if module in OWN_PACKAGES else ROSDEP_KEYS.get(module)
            if key is None:
                unknown.append(f"{name} imports {module}")
            else:
                needs[package].setdefault(key, set()).add(name)
    # msg_config.ros imports the message and service types of the interface by name.
    for endpoint in list(TOPICS.values()) + list(SERVICES.values()):
        key = endpoint.type.split("/")[0]
        needs["msg_config"].setdefault(key, set()).add(f"msg_config.interface: {endpoint.type}")
    return needs, unknown


def manifest_dependencies(path: Path) -> set[str]:
    root = ET.parse(path).getroot()
    return {e.text.strip() for tag in ("depend", "exec_depend") for e in root.iter(tag)}


def test_every_import_of_the_installed_code_has_a_known_dependency_key():
    _, unknown = required_dependencies()
    assert not unknown, (f"{unknown}: add the rosdep key (ROSDEP_KEYS) and the PyPI name "
                         "(PIP_NAMES) here, then the dependency to package.xml and setup.py")


def test_optional_imports_are_lazy_and_come_with_their_extra():
    """An optional engine must not break `import` without it, and `.[extra]` installs it."""
    import ast
    eager = [f"{path.relative_to(ROOT)} imports {module} at its top level"
             for _, path in installed_sources()
             for module in sorted(imported_packages(path, top_level_only=True))
             if module in OPTIONAL_IMPORTS]
    assert not eager, eager
    tree = ast.parse((ROOT / "setup.py").read_text())
    extras = next(ast.literal_eval(k.value) for node in ast.walk(tree)
                  if isinstance(node, ast.Call) for k in node.keywords
                  if k.arg == "extras_require")
    for module, (extra, requirement) in OPTIONAL_IMPORTS.items():
        assert requirement in extras.get(extra, []), f"setup.py extras_require[{extra!r}]"


def test_package_xml_declares_every_third_party_import():
    """Name each import of the installed code in package.xml: rosdep installs what it names."""
    needs, _ = required_dependencies()
    declared = manifest_dependencies(ROOT / "package.xml")
    missing = {key: sorted(files) for package in needs for key, files in needs[package].items()
               if key not in OWN_PACKAGES and key not in declared}
    assert not missing, f"package.xml lacks <exec_depend> for {missing}"


def test_each_packages_manifest_lists_its_own_dependencies():
    """share/<pkg>/package.xml (`ros2 pkg xml <pkg>`): the distribution and what <pkg> uses."""
    needs, _ = required_dependencies()
    for package in OWN_PACKAGES:
        declared = manifest_dependencies(ROOT / "resource/manifests" / package / "package.xml")
        assert "biped_neat" in declared, package
        missing = {key: sorted(files) for key, files in needs[package].items()
                   if key not in declared}
        assert not missing, f"resource/manifests/{package}/package.xml lacks {missing}"


def test_setup_py_requires_every_third_party_python_import():
    """`pip install .` outside ROS: install_requires names the PyPI side of the same imports."""
    import ast
    import re
    tree = ast.parse((ROOT / "setup.py").read_text())
    requires = next(ast.literal_eval(k.value) for node in ast.walk(tree)
                    if isinstance(node, ast.Call) for k in node.keywords
                    if k.arg == "install_requires")
    names = {re.split(r"[\s;\[<>=!~]", r, maxsplit=1)[0].lower() for r in requires}
    needs, _ = required_dependencies()
    used = {module for package in needs for module, key in ROSDEP_KEYS.items()
            if key in needs[package] and module in PIP_NAMES}
    missing = sorted(PIP_NAMES[m] for m in used if PIP_NAMES[m].lower() not in names)
    assert not missing, f"setup.py install_requires lacks {missing}"
