"""Bitwise comparison of two dataset stores (arrays + attrs except timings), as in
tests/dataset/test_resume.py."""
from tests.dataset.test_resume import _contents


def assert_same_items(path: str, reference: str, count: int = 5) -> None:
    got, want = _contents(path), _contents(reference)
    assert sorted(got) == sorted(want) == list(range(count))
    for i in want:
        assert got[i][0] == want[i][0], f"item {i} attrs differ"
        for name, data in want[i][1].items():
            assert got[i][1][name] == data, f"item {i} {name} differs"
