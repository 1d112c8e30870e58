"""The standard library's components (components.hair): `use NAME(...)` finds them."""
