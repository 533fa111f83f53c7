"""Generated code is the generator's output: edit tools/gen_cascade_kernels.py, then `make generate`."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_cascade_kernels_are_the_generators_output():
    spec = importlib.util.spec_from_file_location("gen_cascade_kernels", ROOT / "tools" / "gen_cascade_kernels.py")
    generator = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generator)
    committed = (ROOT / "drivenvh" / "solvers" / "_cascade_generated.py").read_text()
    assert committed == generator.render(), \
        "drivenvh/solvers/_cascade_generated.py differs from tools/gen_cascade_kernels.py: run `make generate`"


def test_star_kernels_are_the_generators_output():
    spec = importlib.util.spec_from_file_location("gen_star_kernels", ROOT / "tools" / "gen_star_kernels.py")
    generator = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generator)
    committed = (ROOT / "drivenvh" / "solvers" / "_rk4_star.py").read_text()
    assert committed == generator.render(), \
        "drivenvh/solvers/_rk4_star.py differs from tools/gen_star_kernels.py: run `make generate`"


def test_chain_kernels_are_the_generators_output():
    spec = importlib.util.spec_from_file_location("gen_chain_kernels", ROOT / "tools" / "gen_chain_kernels.py")
    generator = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generator)
    committed = (ROOT / "drivenvh" / "solvers" / "_rk4_chain.py").read_text()
    assert committed == generator.render(), \
        "drivenvh/solvers/_rk4_chain.py differs from tools/gen_chain_kernels.py: run `make generate`"
