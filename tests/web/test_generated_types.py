"""The committed TypeScript types must equal a fresh generation from the server's schema."""

from __future__ import annotations

from server.tsgen import default_output, generate


def test_generated_types_are_current() -> None:
    committed = default_output().read_text(encoding="utf-8")
    assert committed == generate(), "web/src/generated/api.ts is stale: run python -m server.tsgen"


def test_generated_types_cover_rest_and_wire_models() -> None:
    text = generate()
    for name in ("StateOut", "SnapshotMsg", "DeltaMsg", "TeleopIn", "RunOut", "ParamsIn"):
        assert f"export interface {name} " in text
    assert 'run_state: "idle" | "running" | "paused" | "finished";' in text
