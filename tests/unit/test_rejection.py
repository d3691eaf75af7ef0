"""The rejection reasons have one home (common/rejection.py), read from the annotation schema."""

from bingrasp.common import rejection
from bingrasp.dataset.pictures import REASON_CODES
from bingrasp.scene.glyphs import REASON_COLOURS
from bingrasp.scene.reachability import REASONS


def test_every_schema_reason_has_one_entry_and_every_view_uses_it():
    assert set(rejection.BY_NAME) == set(rejection.schema_reasons()) == set(REASONS)
    assert len({r.code for r in rejection.BY_NAME.values()}) == len(rejection.BY_NAME)  # codes tell reasons apart
    assert set(REASON_CODES) == set(REASONS) and set(REASON_COLOURS) == set(REASONS) | {None}
