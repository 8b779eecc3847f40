import os
import textwrap

import pytest

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from _study_util import SHORT


@pytest.fixture
def write_study(tmp_path):
    """write_study(name, samples=..., controllers=[...], factors="", head="") -> path of a short study."""

    def write(name="short", samples=10, controllers=("adrc", "pi"), factors="", head="", worst=0):
        ctrl = ", ".join(f'"{c}"' for c in controllers)
        h = f'name = "{name}"\nsamples = {samples}\ncontrollers = [{ctrl}]\nsampler = "lhs"\n' + head
        p = tmp_path / f"{name}.toml"
        p.write_text(textwrap.dedent(SHORT.format(head=h, factors=factors, worst=worst)))
        return p

    return write
