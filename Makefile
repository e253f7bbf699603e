# Urushi — `make test` and `make demo` work on a fresh clone with only Python and make.
SHELL := /bin/bash
VENV   := .venv
VENV42 := .venv-42
PY     := $(VENV)/bin/python
PY42   := $(VENV42)/bin/python
ENV_DEPS := requirements/pins.txt pyproject.toml tools/make_venv.sh
# pytest exits 5 when it collected nothing: that is broken setup, never success.
PYTEST = run_pytest() { "$$@" || { rc=$$?; [ $$rc -eq 5 ] && echo "urushi: no tests were collected: the test setup is broken" >&2; return $$rc; }; }; run_pytest

.PHONY: all env test test-core test-bpy test-42 test-blender demo bench bench-peers mutate fuzz extension release clean

all: test

env: $(VENV)/.urushi-ready $(VENV42)/.urushi-ready

$(VENV)/.urushi-ready: $(ENV_DEPS)
	bash tools/make_venv.sh 3.13 $(VENV)

$(VENV42)/.urushi-ready: $(ENV_DEPS)
	bash tools/make_venv.sh 3.11 $(VENV42)

## test: core suites and bpy integration on Blender 5.2, bpy integration on Blender 4.2
test: test-core test-bpy test-42

test-core: $(VENV)/.urushi-ready
	@$(PYTEST) $(PY) -m pytest tests/core tests/realdata -q

test-bpy: $(VENV)/.urushi-ready
	@$(PYTEST) $(PY) -m pytest tests/bpy -q

test-42: $(VENV42)/.urushi-ready
	@$(PYTEST) $(PY42) -m pytest tests/bpy -q

## test-blender: end-to-end tests in a real Blender binary (Debian package in a chroot)
test-blender: $(VENV)/.urushi-ready
	@$(PYTEST) $(PY) -m pytest tests/blender -q

## demo: the whole pipeline on generated sample data, into out/demo/
demo: $(VENV)/.urushi-ready
	$(PY) -m urushi demo --out out/demo

## bench: accuracy-versus-time benchmarks into docs/benchmarks.md
bench: $(VENV)/.urushi-ready
	$(PY) benchmarks/run.py

## bench-peers: install the peers the bench compares against (Open3D, colour-hdri, HDRutils, Mitsuba 3)
##              into .venv, pins of pins.txt kept; Open3D also needs the system's libusb-1.0-0
bench-peers: $(VENV)/.urushi-ready
	$(PY) -m pip install -r requirements/bench.txt -c requirements/pins.txt

## mutate: mutation testing of the core numerics (cosmic-ray), within MUTATE_BUDGET seconds
##         (default 1800; MUTATE_MODULES="microfacet regression" picks modules); scores in docs/testing.md
MUTATE_BUDGET ?= 1800
mutate: $(VENV)/.urushi-ready
	$(PY) tools/mutate/run.py --budget-s $(MUTATE_BUDGET) $(if $(MUTATE_MODULES),--modules $(MUTATE_MODULES))

## fuzz: 200 seeded mutations of every input format through the CLI (docs/reliability.md)
fuzz: $(VENV)/.urushi-ready
	@mkdir -p out
	$(PY) tools/fuzz.py --per-format 200 --json out/fuzz.json

## extension: per-platform extension zips in dist/
extension: $(VENV)/.urushi-ready
	$(PY) tools/build_extension.py

## release: bump (VERSION=X.Y.Z), build and validate the zips, SHA256SUMS, RELEASE_NOTES.md (DRAFT=1: no contact needed)
release: $(VENV)/.urushi-ready
	$(PY) tools/release.py $(if $(VERSION),--version $(VERSION)) $(if $(DRAFT),--draft)

clean:
	rm -rf $(VENV) $(VENV42) dist out .pytest_cache
