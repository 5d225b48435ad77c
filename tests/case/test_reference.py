"""docs/case-reference.md is generated from the schema; the examples are valid cases."""

from pathlib import Path

import pytest

from femdem.case.load import load_case
from femdem.case.reference import reference

ROOT = Path(__file__).resolve().parents[2]


def test_committed_reference_is_generated():
    committed = (ROOT / "docs" / "case-reference.md").read_text()
    assert committed == reference(), "regenerate: python -m femdem.case.reference > docs/case-reference.md"


def test_every_schema_key_is_documented():
    from femdem.case import schema as S
    from femdem.case.reference import SECTIONS

    documented = {m for _, m, _ in SECTIONS}
    for model in (S.DEM, S.Packing, S.FEM, S.FEBox, S.Pressure, S.Support, S.Velocity, S.Region, S.Output, S.Run):
        assert model in documented
        for name, field in model.model_fields.items():
            assert field.description, f"{model.__name__}.{name} has no description"


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "examples").glob("*.toml")))
def test_examples_validate(name):
    load_case(ROOT / "examples" / name)
