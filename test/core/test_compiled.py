"""The compiled loops' cache: stamped by the whole package, so no loop keeps a stale callee."""

from aco_planner.core import compiled
from aco_planner.core.search.kernels import search_resume


def test_the_package_loops_are_cached_under_the_package_stamp():
    locator = search_resume._cache._impl._locator
    assert type(locator).__name__.startswith('Package')
    assert locator.get_source_stamp() == compiled.package_stamp()


def test_the_stamp_changes_with_any_source_file(tmp_path, monkeypatch):
    (tmp_path / 'a.py').write_text('x = 1\n')
    (tmp_path / 'sub').mkdir()
    (tmp_path / 'sub' / 'b.py').write_text('y = 2\n')
    monkeypatch.setattr(compiled, 'PACKAGE', tmp_path)
    compiled.package_stamp.cache_clear()
    try:
        before = compiled.package_stamp()
        compiled.package_stamp.cache_clear()
        (tmp_path / 'sub' / 'b.py').write_text('y = 3\n')     # a callee's file, say
        assert compiled.package_stamp() != before
    finally:
        monkeypatch.undo()
        compiled.package_stamp.cache_clear()


def test_functions_outside_the_package_keep_numba_s_own_locators(tmp_path):
    elsewhere = tmp_path / 'mod.py'
    elsewhere.write_text('def f():\n    return 1\n')
    namespace = {}
    exec(compile(elsewhere.read_text(), str(elsewhere), 'exec'), namespace)
    from numba.core import caching
    impl = getattr(caching, 'CacheImpl', None) or caching._CacheImpl
    ours = [c for c in impl._locator_classes if c.__name__.startswith('Package')]
    assert len(ours) == 3
    assert all(c.from_function(namespace['f'], str(elsewhere)) is None for c in ours)
