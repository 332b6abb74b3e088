"""Envelope equality for the tests: every field, arrays element by element, exactly."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from hump_predictor.service.envelope import Envelope, RetarderAdvice


def assert_same_envelope(got: Envelope | RetarderAdvice, want: Envelope | RetarderAdvice) -> None:
    """``got`` equals ``want`` in every field, exactly; NaN equals NaN."""
    for field in dataclasses.fields(want):
        a, b = getattr(got, field.name), getattr(want, field.name)
        if isinstance(b, RetarderAdvice):
            assert_same_envelope(a, b)
        elif isinstance(b, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=field.name)
        elif isinstance(b, float) and math.isnan(b):
            assert isinstance(a, float) and math.isnan(a), field.name
        else:
            assert a == b, (field.name, a, b)
