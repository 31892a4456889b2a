"""Fixtures of the rendering tests: the biped model on the default terrain grid, the reference
gait and flat ground."""

import pytest

from plaid.motion.reference import ReferenceGait
from plaid.physics.biped import build_model
from plaid.physics.terrain import TerrainGrid, TerrainProfile


@pytest.fixture(scope="module")
def model():
    return build_model(TerrainGrid(), substeps=16)


@pytest.fixture(scope="module")
def gait():
    return ReferenceGait()


@pytest.fixture(scope="module")
def flat():
    return TerrainProfile.flat(TerrainGrid())
