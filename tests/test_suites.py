from bench.registries import baselines
from bench.suites import COVERAGE, SUITES, get_suite


def test_every_registered_method_is_covered_by_the_full_suite():
    covered = {m for m, _, _ in COVERAGE}
    assert set(baselines) <= covered, f"methods missing from bench.suites.COVERAGE: {set(baselines) - covered}"
    for m, _, task in COVERAGE:
        assert task in baselines.get(m).tasks


def test_smoke_and_full_have_the_same_cells_and_default_is_a_subset():
    strip = lambda cells: {(c.method, c.dataset, c.task, c.seed) for c in cells}  # noqa: E731
    assert strip(SUITES["smoke"]) == strip(SUITES["full"])
    assert strip(get_suite("default")) <= strip(SUITES["full"])
