"""soarlab/_numba.py: a module's numba cache files go when the sources they were built from change,
and stay while they do not."""

from __future__ import annotations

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
    assert len(_numba.sources_digest()) == 64
