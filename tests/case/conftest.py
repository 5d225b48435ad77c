"""Fixtures of the case tests."""

import textwrap

import pytest

@pytest.fixture
def write_case(tmp_path):
    def write(text, name="case.toml"):
        path = tmp_path / name
        path.write_text(textwrap.dedent(text))
        return path
    return write
