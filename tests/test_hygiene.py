"""The test-suite's own guards: the checkout guard of conftest.py sees every kind of write."""
from __future__ import annotations

import os

from conftest import _changes, _tree_state


def test_checkout_guard_sees_new_changed_and_deleted_files(tmp_path):
    (tmp_path / "a.txt").write_text("a")
    (tmp_path / "b.txt").write_text("b")
    (tmp_path / "__pycache__").mkdir()
    before = _tree_state(tmp_path)
    assert sorted(before) == ["a.txt", "b.txt"]
    (tmp_path / "c.txt").write_text("c")
    (tmp_path / "empty").mkdir()
    (tmp_path / "b.txt").unlink()
    st = os.stat(tmp_path / "a.txt")
    os.utime(tmp_path / "a.txt", ns=(st.st_atime_ns, st.st_mtime_ns + 1))  # same bytes, rewritten
    (tmp_path / "__pycache__" / "x.pyc").write_bytes(b"ignored")
    (tmp_path / "_fkc.cpython-311-x86_64-linux-gnu.so").write_bytes(b"ignored")
    assert _changes(before, _tree_state(tmp_path)) == ["new      c.txt", "new      empty/",
                                                         "deleted  b.txt", "modified a.txt"]
