"""The vectorised statusword flags agree with the scalar state decoding, for every statusword."""

import numpy as np

from exowalk.hardware import cia402 as c4


def test_flags_match_decode_for_all_statuswords():
    sw = np.arange(1 << 16, dtype=np.int64)
    fault = np.zeros(sw.size, bool)
    enabled = np.zeros(sw.size, bool)
    c4.statusword_flags(sw, fault, enabled)
    states = np.array([c4.decode_statusword(int(s)) for s in sw])
    assert np.array_equal(fault, np.isin(states, [c4.State.FAULT, c4.State.FAULT_REACTION_ACTIVE]))
    assert np.array_equal(enabled, states == c4.State.OPERATION_ENABLED)
