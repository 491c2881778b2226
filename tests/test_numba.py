"""soarlab/_numba.py: a module's numba cache files go when the sources they were built from change,
and stay while they do not."""

from __future__ import annotations

import pytest

from soarlab import _numba


def test_cache_files_go_when_the_sources_change_and_stay_otherwise(tmp_path, monkeypatch):
    module = tmp_path / "kernels.py"
    module.write_text("")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    files = [cache / "kernels._advance-10.py311.nbi", cache / "kernels._advance-10.py311.1.nbc"]
    other = cache / "engine.fly-3.py311.nbi"  # another module's: never touched
    for path in (*files, other):
        path.write_text("machine code")
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(_numba, "sources_digest", lambda: "sources v1")

    _numba.drop_stale_cache(str(module))  # no stamp yet: caches of unknown sources go
    assert not any(path.exists() for path in files) and other.exists()
    assert (cache / "kernels.sources").read_text() == "sources v1"

    for path in files:
        path.write_text("machine code")
    _numba.drop_stale_cache(str(module))  # the same sources: kept
    assert all(path.exists() for path in files)

    monkeypatch.setattr(_numba, "sources_digest", lambda: "sources v2")
    _numba.drop_stale_cache(str(module))  # a source changed: gone, new stamp
    assert not any(path.exists() for path in files) and other.exists()
    assert (cache / "kernels.sources").read_text() == "sources v2"


def test_the_digest_covers_every_listed_source():
    assert all((_numba._PACKAGE / name).is_file() for name in _numba.SOURCES)
    assert len(_numba.sources_digest()) == 64  # a sha256 hex digest, as the stamps hold


@pytest.fixture
def package_copy(tmp_path, monkeypatch):
    """A copy of ``SOURCES`` standing in for the package, with ``sources_digest``'s cache cleared."""
    for name in _numba.SOURCES:
        copy = tmp_path / name
        copy.parent.mkdir(parents=True, exist_ok=True)
        copy.write_bytes((_numba._PACKAGE / name).read_bytes())
    monkeypatch.setattr(_numba, "_PACKAGE", tmp_path)
    _numba.sources_digest.cache_clear()
    yield tmp_path
    _numba.sources_digest.cache_clear()


def fresh_digest() -> str:
    _numba.sources_digest.cache_clear()
    return _numba.sources_digest()


def test_the_digest_changes_with_any_byte_of_any_source_and_only_then(package_copy, monkeypatch):
    original = fresh_digest()
    assert fresh_digest() == original  # re-reading unchanged files
    for name in _numba.SOURCES:
        path = package_copy / name
        source = path.read_bytes()
        middle = len(source) // 2
        path.write_bytes(source[:middle] + bytes([source[middle] ^ 1]) + source[middle + 1 :])
        assert fresh_digest() != original, f"an edit to {name} went unnoticed"
        path.write_bytes(source)
        assert fresh_digest() == original, name  # contents alone count, not the file's mtime
    # Swapping two files' contents is an edit of both.
    first, second = (package_copy / name for name in _numba.SOURCES[:2])
    a, b = first.read_bytes(), second.read_bytes()
    first.write_bytes(b)
    second.write_bytes(a)
    assert fresh_digest() != original
    first.write_bytes(a)
    second.write_bytes(b)
    assert fresh_digest() == original
    # A source added to the list counts, even an empty one.
    (package_copy / "extra.py").write_bytes(b"")
    monkeypatch.setattr(_numba, "SOURCES", (*_numba.SOURCES, "extra.py"))
    assert fresh_digest() != original
