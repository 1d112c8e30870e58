# hairc: two commands on a fresh clone: `make demo` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# The Khronos glTF validator (npm), which the export tests run on every .glb/.gltf they write.
VALIDATOR := .cache/gltf-validator/node_modules/gltf-validator/package.json
# A headless Chromium for the viewer's tests (tests/test_view.py): Debian's package, installed
# when missing and make runs as root; elsewhere those tests skip, saying what they need.
CHROMIUM := .cache/chromium.stamp

.PHONY: demo test lint fmt docs figures gallery bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	# the kernels, compiled once ahead of the first command, saying so (src/hairc/warmup.py)
	$(BIN)/python -m hairc.warmup
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p out
	$(BIN)/hairc demo -o out

$(VALIDATOR):
	mkdir -p .cache/gltf-validator
	npm install --prefix .cache/gltf-validator --no-audit --no-fund gltf-validator

$(CHROMIUM):
	mkdir -p .cache
	command -v chromium >/dev/null || [ "$$(id -u)" != 0 ] || \
		{ apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; }
	command -v chromium >/dev/null || echo "no chromium: the viewer's browser tests will skip"
	touch $(CHROMIUM)

test: $(STAMP) $(VALIDATOR) $(CHROMIUM)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check src tests bench tools
	$(BIN)/ruff format --check src tests bench tools

fmt: $(STAMP)
	$(BIN)/ruff format src tests bench tools
	$(BIN)/ruff check --fix src tests bench tools

# the docs' reference tables and docs/ERRORS.md, from the registries (a test fails when stale)
docs: $(STAMP)
	$(BIN)/python -m hairc.reference

# the paper's figures: every panel of tools/paper_figures.py (scripts in examples/paper/) into
# docs/images/paper/*.png, and docs/PAPER.md from the same table (a test fails when stale);
# one picture per primitive (tools/primitive_figures.py) into docs/images/primitives/
figures: $(STAMP)
	$(BIN)/python tools/paper_figures.py
	$(BIN)/python tools/primitive_figures.py

# the standard library's gallery: every stdlib style rendered as shipped into
# docs/images/gallery/*.png, and the README's gallery table (a test fails when stale)
gallery: $(STAMP)
	$(BIN)/python tools/gallery.py

bench: $(STAMP)
	$(BIN)/python bench/compile.py

clean:
	rm -rf $(VENV) out build *.egg-info src/*.egg-info
