# mpeg4fa — two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
SOURCES := $(shell find mpeg4fa models facedefs conformance/cases -type f \( -name "*.py" -o -name "*.csv" -o -name "*.toml" -o -name "*.wrl" -o -name "*.gz" -o -name "*.json" -o -name "*.c" -o -name "*.npz" -o -name "*.fap" -o -name "*.bt" -o -name "*.md" -o -name "*.js" -o -name "*.css" \) 2>/dev/null) pyproject.toml setup.py tools/web/package-lock.json
DEMO_OUT ?= demo_out

.PHONY: install test demo bench figures model gallery conformance-regen fuzz docs clean

install: $(STAMP)

# Non-editable install (package data must come from the wheel); reinstalled when sources change.
$(STAMP): $(SOURCES)
	bash tools/system_deps.sh
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	rm -rf build *.egg-info   # a stale setuptools build/ would ship files the sources no longer have
	$(PY) -m pip install --quiet ".[test]"
	touch $(STAMP)

# The suite runs against the installed wheel: -P keeps the checkout off sys.path (tests/test_shipped.py checks it).
test: $(STAMP)
	bash tools/system_deps.sh --test
	VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow $(PY) -P -m pytest tests

demo: $(STAMP)
	VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow $(VENV)/bin/mpeg4fa demo -o $(DEMO_OUT)

bench: $(STAMP)
	@for b in benchmarks/*.py; do \
	  case $$b in benchmarks/_*) continue;; *fuzz_*) args="--seconds 60";; *) args="";; esac; \
	  echo "== $$b $$args"; VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow $(PY) $$b $$args || exit 1; done
	$(PY) benchmarks/_record.py

# the docs' figure tables from benchmarks/results/*.json (what the benchmarks recorded; tests/test_figures.py)
figures:
	python3 benchmarks/_record.py

model: $(STAMP)
	$(PY) -m mpeg4fa.authoring.default_model models

# docs/gallery.md and docs/img/gallery/: the real streams of ../shared/realdata on the default face (issue #19)
gallery: $(STAMP)
	VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow $(PY) tools/gallery.py

# long fuzz runs (goal: 0 crashes); FUZZ_SECONDS per parser
FUZZ_SECONDS ?= 300
fuzz: $(STAMP)
	$(PY) benchmarks/fuzz_scene.py --seconds $(FUZZ_SECONDS)
	$(PY) benchmarks/fuzz_fap.py --seconds $(FUZZ_SECONDS)
	$(PY) benchmarks/fuzz_hostile.py --seconds $(FUZZ_SECONDS)
	$(PY) benchmarks/fuzz_fba.py --seconds $(FUZZ_SECONDS)

conformance-regen: $(STAMP)
	$(PY) conformance/regen.py

# the documentation site (mkdocs + material, from docs/; the test suite builds it too)
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

clean:
	rm -rf $(VENV) build *.egg-info $(DEMO_OUT) site
