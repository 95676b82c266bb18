# Set-up and everyday commands. Every target creates .venv and installs the package if needed.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test validate bench lint clean docs

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/epifinger demo -o demo_out --force

# the default suite spread over every core (pytest-xdist); one pytest process keeps a
# second core idle most of the time
test: $(STAMP)
	$(PY) -m pytest -q -n auto

validate: $(STAMP)
	$(PY) -m pytest -q -s -m validate

bench: $(STAMP)
	$(PY) benchmarks/bench_step.py

# style checks (ruff, the rules of pyproject.toml's [tool.ruff])
lint: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,lint]'
	$(PY) -m ruff check src tests benchmarks studies

# API reference from the docstrings (pdoc), HTML in build/api/ (not committed): open
# build/api/index.html. The prose docs are docs/*.md (docs/TUTORIAL.md first).
DOCS_STAMP := $(VENV)/.docs-installed

$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,docs]'
	touch $(DOCS_STAMP)

# the public modules that pdoc would not reach: those of a package with an __all__
DOC_MODULES = $(PY) -c "import pkgutil, sys, epifinger; print(' '.join(m.name for m in \
	pkgutil.walk_packages(epifinger.__path__, 'epifinger.') if '._' not in m.name and \
	hasattr(sys.modules[m.name.rpartition('.')[0]], '__all__')))"

docs: $(DOCS_STAMP)
	rm -rf build/api
	$(PY) -m pdoc --docformat numpy --output-directory build/api epifinger $$($(DOC_MODULES))
	@echo "API reference: build/api/index.html"

clean:
	rm -rf $(VENV) demo_out build src/*.egg-info
