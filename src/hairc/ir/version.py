"""The IR's version: it changes whenever the IR's shape does (a field, a kind or a type added,
removed or renamed). `IR_SHAPE` is the fingerprint of the shape this version names; a test
recomputes it (`codec.shape_fingerprint`) and fails when they differ, so a shape change cannot
land without a new version. `from_json` refuses an IR of another version."""

IR_VERSION = 2
IR_SHAPE = "8a177ad4749d5936"
