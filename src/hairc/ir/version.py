"""The IR's version and the shape it names.

The version changes whenever an IR that one hairc writes could be misread or refused by
another of the same version: a field, a type or an enumeration choice added, removed, renamed
or retyped, or a registry kind removed or changed. Adding a registry kind (a primitive, a
falloff) is additive: older IR files still read the same, so the version stays and the new kind
gets its line in IR_KINDS. `codec.shape_fingerprint` recomputes both; a test fails when they
differ from these, so a change of shape cannot land unnoticed. `from_json` refuses an IR of
another version."""

IR_VERSION = 3

# the digest of every type reachable from Style, registry kinds aside
IR_SHAPE = "9f063ae13f87b0ff"

# the digest of each registry kind's fields (family:kind)
IR_KINDS = {
    "falloff:constant": "460d7ff27bf616a2",
    "falloff:exponential": "95ba037cd468a089",
    "falloff:inverse_power": "f8aab21d15b86ed6",
    "falloff:product": "664efb0bb252c5e7",
    "falloff:smooth": "d5ac82599b86104c",
    "primitive:arc_current": "3f03ad9a926f11b8",
    "primitive:comb": "3b862d5d08b6f2db",
    "primitive:ellipsoid_charge": "51b63b7f27a65873",
    "primitive:gather": "fec7496ac799b2a4",
    "primitive:line_charge": "b86095c099888ee1",
    "primitive:linear_current": "8b6eb71e0bfbf183",
    "primitive:point_charge": "fc2c1d15547f0727",
    "primitive:uniform_field": "0921d7c9d6881719",
    "primitive:volume_wave": "f3711ec2f986c401",
}
