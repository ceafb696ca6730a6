"""CI: every package of the source tree is in the wheel, and each imports from the wheel itself.

    python .ci/wheel_check.py WHEEL_DIR     (the wheel's contents, unpacked)
"""
import importlib
import sys
from pathlib import Path

wheel = Path(sys.argv[1]).resolve()
sys.path.insert(0, str(wheel))
source = {"model": "davi.model", "control": "davi.control", "viewer": "davi.viewer", "data": "davi.data"}
missing, outside = [], []
for folder, package in source.items():
    for init in sorted(Path(folder).rglob("__init__.py")):
        name = ".".join([package, *init.parent.relative_to(folder).parts])
        if not (wheel / name.replace(".", "/") / "__init__.py").exists():
            missing.append(name)
            continue
        module = importlib.import_module(name)
        if not Path(module.__file__).resolve().is_relative_to(wheel):
            outside.append(f"{name} from {module.__file__}")
for what, names in (("not in the wheel (add them to pyproject's packages)", missing),
                    ("imported from outside the wheel", outside)):
    if names:
        sys.exit(f"wheel check: {what}: {', '.join(names)}")
print(f"wheel check: {sum(1 for _ in wheel.rglob('__init__.py'))} packages, all in the wheel and imported from it")
