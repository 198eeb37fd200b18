"""The warm-up that compiles the kernels before the workers start
(tests/warmup.py) must not rot silently: conftest.py only reports a stack that
fails. Each stack runs here, in-process (its kernels are cached by then)."""
import pytest
from warmup import GROUPS, STACKS


def test_every_stack_is_in_a_group_once():
    assert sorted(n for g in GROUPS for n in g) == sorted(STACKS)


@pytest.mark.parametrize("name", sorted(STACKS))
def test_stack_runs(name):
    STACKS[name]()
