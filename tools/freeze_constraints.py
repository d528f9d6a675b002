"""Print the pip-installed distributions of the venv as a constraints file."""
import importlib.metadata as md

pins = {}
for dist in md.distributions():
    if (dist.read_text("INSTALLER") or "").strip() != "pip":
        continue  # colcon-built packages register egg-info without an installer
    name = dist.metadata["Name"].lower().replace("_", "-")
    if name not in ("pip", "setuptools", "wheel"):
        pins[name] = dist.version
print("# Every Python package of the workspace, pinned. Regenerate with `make constraints`.")
for name in sorted(pins):
    print(f"{name}=={pins[name]}")
