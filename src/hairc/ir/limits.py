"""Budgets: the largest job a style may ask for. The checker reports a script over one with
E0506 naming it; `from_json` refuses an IR over one; the runtime checks the budgets that only it
can compute (memory, vertices) before the work they bound."""

MAX_HAIRS = 200_000
MAX_STEPS = 20_000
MAX_PRIMITIVES = 10_000
MAX_IMAGE_SIZE = 8192  # pixels per side of a rendered image
MAX_SUPERSAMPLE = 4
MAX_GRID = 4096  # rings or sectors of a polar grid over the scalp
MAX_SHADOW_RESOLUTION = 4096
MIN_SHADOW_RESOLUTION = 64
MAX_DEPTH_MAP_RESOLUTION = 2048
MIN_DEPTH_MAP_RESOLUTION = 16
MAX_LIGHTS = 8
MAX_NOISE_SCALES = 8
MAX_LOCKS = 100_000  # locks of a curl (`locks(count: N)`)
MAX_SPP = 65_536  # samples per pixel of `hairc render --engine mitsuba`
DEFAULT_SPP = 32  # ... and the number it takes when `--spp` is not given
MIN_PANEL_SIZE = 160  # pixels of a `hairc viz` panel: smaller ones leave no room for labels
MAX_PANEL_SIZE = 4096
