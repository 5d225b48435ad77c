"""Shared meshes for the FEM tests."""

import pytest

from femdem.fem import ElementType
from femdem.fem.verification import CONCRETE, distorted_box  # noqa: F401 (used by the tests)


@pytest.fixture(params=[ElementType.HEX8, ElementType.TET4], ids=["hex8", "tet4"])
def elem_type(request):
    return request.param
