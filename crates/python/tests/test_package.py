"""The installed package: one abi3 wheel, and `import slung` without any optional extra."""

from __future__ import annotations

import importlib.metadata
import pathlib
import subprocess
import sys
import textwrap

import pytest

import slung

# The extras (`[plot]`) and the training libraries a user may or may not have installed.
OPTIONAL = ("matplotlib", "pettingzoo", "torch", "skrl", "stable_baselines3", "benchmarl")


def test_import_slung_needs_no_optional_extra():
    # A fresh interpreter in which every optional package is missing, as after installing the wheel alone.
    code = textwrap.dedent(
        f"""
        import sys

        class Missing:
            def find_spec(self, name, path=None, target=None):
                if name.partition(".")[0] in {OPTIONAL!r}:
                    raise ModuleNotFoundError(f"No module named {{name!r}} (blocked)", name=name)
                return None

        sys.meta_path.insert(0, Missing())
        import gymnasium
        import slung
        import slung.envs

        env = gymnasium.make("slung/Hover-v0")
        env.reset(seed=0)
        env.step(env.action_space.sample())
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, f"`import slung` needs an optional package:\n{done.stderr}"


@pytest.mark.skipif(sys.platform == "win32", reason="a .pyd's name does not say abi3")
def test_the_extension_is_one_abi3_module_for_every_cpython_from_3_9():
    # A build for one interpreter is named _slung.cpython-311-x86_64-linux-gnu.so and tagged cp311-cp311.
    assert pathlib.Path(slung._slung.__file__).name == "_slung.abi3.so"
    wheel = importlib.metadata.distribution("slung").read_text("WHEEL") or ""
    tags = [line.split(":", 1)[1].strip() for line in wheel.splitlines() if line.startswith("Tag:")]
    assert tags and all(tag.startswith("cp39-abi3-") for tag in tags), tags
