from bench.methods.registry import methods as baselines
from bench.datasets.registry import datasets
from bench.run.suites import COVERAGE, FULL_ONLY, SUITES, get_suite


def test_every_registered_method_is_covered_by_the_full_suite():
    covered = {c.method for c in COVERAGE + FULL_ONLY}
    assert set(baselines) <= covered, f"methods missing from bench.run.suites.COVERAGE: {set(baselines) - covered}"
    for c in COVERAGE + FULL_ONLY:
        assert c.task in baselines.get(c.method).tasks and c.dataset in datasets


def test_smoke_is_part_of_full_and_default_part_of_smoke():
    strip = lambda cells: {(c.method, c.dataset, c.task, c.split, c.seed) for c in cells}  # noqa: E731
    assert strip(SUITES["smoke"]) <= strip(SUITES["full"])
    assert {(c.method, c.dataset) for c in get_suite("default")} <= {(c.method, c.dataset) for c in SUITES["smoke"]}
