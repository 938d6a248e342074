"""The design cache: computes once, returns the same value, can be switched off."""

from vlab import cache


def test_cached_value_is_reused(tmp_path, monkeypatch):
    monkeypatch.setenv("VLAB_CACHE", str(tmp_path))
    calls = []

    def compute():
        calls.append(1)
        return {"gain": 1.5}
    assert cache.cached_design("t", (1, 2), compute) == {"gain": 1.5}
    assert cache.cached_design("t", (1, 2), compute) == {"gain": 1.5}
    assert len(calls) == 1
    cache.cached_design("t", (1, 3), compute)     # another key
    assert len(calls) == 2


def test_cache_can_be_switched_off(monkeypatch):
    monkeypatch.setenv("VLAB_CACHE", "off")
    calls = []
    for _ in range(2):
        cache.cached_design("t", 0, lambda: calls.append(1))
    assert len(calls) == 2
