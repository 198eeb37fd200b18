"""The docstring examples of every module of certify and octree run and give what they show."""
import doctest
import importlib
import pkgutil

import pytest

import certify
import octree


def _modules():
    out = []
    for pkg in (certify, octree):
        out.append(pkg.__name__)
        out += [f"{pkg.__name__}.{i.name}" for i in pkgutil.iter_modules(pkg.__path__)
                if i.name != "__main__"]        # __main__ runs the command line
    return out


MODULES = _modules()


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    out = []
    for test in finder.find(mod):
        runner.run(test, out=out.append)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, "".join(out)


def test_the_examples_are_found():
    # the modules with examples are seen, and a failing example fails
    finder = doctest.DocTestFinder(exclude_empty=True)
    found = {name for name in MODULES
             if any(t.examples for t in finder.find(importlib.import_module(name)))}
    assert {"certify", "certify.interval", "certify.mechanism", "certify.triple",
            "octree", "octree.maps"} <= found
    bad = doctest.DocTestParser().get_doctest(">>> 1 + 1\n3\n", {}, "bad", None, 0)
    runner = doctest.DocTestRunner()
    runner.run(bad, out=lambda s: None)
    assert runner.summarize(verbose=False).failed == 1


def test_both_interval_class_examples():
    # the examples of certify.Interval's class and module docstrings run as doctests
    tests = {t.name: t for t in doctest.DocTestFinder().find(importlib.import_module(
        "certify.interval"))}
    for key in ("certify.interval", "certify.interval.Interval"):
        assert len(tests[key].examples) >= 4
        runner = doctest.DocTestRunner()
        runner.run(tests[key], out=lambda s: None)
        assert runner.summarize(verbose=False).failed == 0, key
