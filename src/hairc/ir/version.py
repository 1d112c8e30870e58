"""The IR's version and the shape it names.

The version changes whenever an IR that one hairc writes could be misread or refused by
another of the same version: a field, a type or an enumeration choice added, removed, renamed
or retyped, or a registry kind removed or changed. Adding a registry kind (a primitive, a
falloff) is additive: older IR files still read the same, so the version stays and the new kind
gets its line in IR_KINDS. `codec.shape_fingerprint` recomputes both; a test fails when they
differ from these, so a change of shape cannot land unnoticed. `from_json` refuses an IR of
another version."""

IR_VERSION = 7

# the digest of every type reachable from Style, registry kinds aside
IR_SHAPE = "e422b548e6143b40"

# the digest of each registry kind's fields (family:kind)
IR_KINDS = {
    "falloff:constant": "460d7ff27bf616a2",
    "falloff:exponential": "95ba037cd468a089",
    "falloff:inverse_power": "f8aab21d15b86ed6",
    "falloff:product": "664efb0bb252c5e7",
    "falloff:smooth": "d5ac82599b86104c",
    "primitive:arc_current": "26358b6858015136",
    "primitive:comb": "5b8e0385594a3035",
    "primitive:ellipsoid_charge": "d6f3f1b372dd324b",
    "primitive:gather": "63e4603b4b412f17",
    "primitive:line_charge": "9fbed9cf8ba95294",
    "primitive:linear_current": "809929c90fa5120a",
    "primitive:plait": "f6a3c4aaf7f1ff5f",
    "primitive:point_charge": "29c2eefb1acca07c",
    "primitive:uniform_field": "3a6ffb34af16fa64",
    "primitive:volume_wave": "b6a8d62588e42390",
}
