# Two commands on a fresh clone: `make demo` (the main job) and `make test`.
# Both create .venv when missing and install the package with its extras; later runs reuse it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: demo test bench lint venv clean

$(STAMP): setup.py setup.cfg package.xml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[ros,plot,test]'
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/carbody-monitor demo --out $(OUT)

test: $(STAMP)
	$(PY) -m ruff check carbody_monitor sim_node test bench
	$(PY) -m mypy
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) bench/run_all.py

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info
