"""scripts/study/variants.py: how a variant is written on the command line."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts" / "study"))

import variants  # noqa: E402


def test_a_variant_is_a_name_and_typed_settings() -> None:
    assert variants.parse_variant("law") == ("law", ())
    name, settings = variants.parse_variant(
        "uu:lattice.unseen_unknown=true,lattice.migrate_cluster=3,dead_band=0.01")
    assert name == "uu"
    assert settings == (("lattice.unseen_unknown", True), ("lattice.migrate_cluster", 3),
                        ("dead_band", 0.01))


@pytest.mark.parametrize("text", ["", ":lattice.growth=false", "uu:lattice.growth",
                                  "a-b:lattice.growth=false"])
def test_a_bad_variant_is_refused(text: str) -> None:
    with pytest.raises(ValueError, match="variant"):
        variants.parse_variant(text)


def test_only_one_variant_may_be_the_defaults(tmp_path, capsys) -> None:
    # Two variants without settings would be the same runs under two names.
    with pytest.raises(SystemExit):
        variants.main(["--variant", "law", "--variant", "base", "--folder", str(tmp_path)])
    assert "at most one variant without settings" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
