"""``skelcli.check.runner``: checking many files with a configuration, as ``skelcli check``
does (re-exported from ``skelcli.commands.check``).

    from skelcli.check.runner import Settings, check_files, collect
    results = check_files(collect(["assets/"]), Settings(fail_on="warning"))
"""

from __future__ import annotations

from ..commands.check.config import Settings, load_settings
from ..commands.check.formats import FileResult
from ..commands.check.runner import check_files, collect

__all__ = ["FileResult", "Settings", "check_files", "collect", "load_settings"]
