"""The public API: every name exported by ``adcs_opt`` imports, has a docstring, and is listed in the
README's "Python API" section (so the table and the package cannot drift apart)."""

from __future__ import annotations

from pathlib import Path

import adcs_opt


def _python_api_section() -> str:
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    start = text.index("## Python API")
    return text[start : text.index("\n## ", start + 1)]


def test_every_export_imports_has_a_docstring_and_is_in_the_readme():
    section = _python_api_section()
    missing_doc, missing_readme = [], []
    for name in adcs_opt.__all__:
        obj = getattr(adcs_opt, name)
        if not (obj.__doc__ or "").strip():
            missing_doc.append(name)
        if f"`{name}" not in section and f"{name}(" not in section and f" {name}`" not in section:
            missing_readme.append(name)
    assert not missing_doc, f"exports without a docstring: {missing_doc}"
    assert not missing_readme, f"exports missing from the README's Python API section: {missing_readme}"
