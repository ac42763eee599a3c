"""core.realtime: what is set up is frozen out of the garbage collector's full walks."""

import gc

from core.realtime import freeze_setup


def test_freeze_setup_moves_what_exists_out_of_the_collectors_walk() -> None:
    kept = [[i] for i in range(1000)]  # containers the collector tracks
    frozen = freeze_setup()
    try:
        assert frozen >= len(kept) and gc.get_freeze_count() == frozen
        tracked = {id(o) for o in gc.get_objects()}
        assert not any(id(k) in tracked for k in kept)  # no longer walked
        made_after = [[0]]
        assert id(made_after[0]) in {id(o) for o in gc.get_objects()}
    finally:
        gc.unfreeze()
