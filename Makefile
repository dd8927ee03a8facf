# Developer and CI entry points. Everything installs into ./.venv with the pins of constraints.txt
# (a lock of every direct, optional and test dependency; `make lock` refreshes it).
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip install -q -c constraints.txt
ALL_EXTRAS := test,bluesky,ray,torchrl,supersuit,gis,fast,dev

.PHONY: install install-run install-rllib demo test test-slow test-rllib lock-rllib test-all test-latest test-compat test-wheel lock lint docs bench clean

$(PY):
	python3 -m venv $(VENV)

# The package with its compiled kernels (what the main job needs; numba is the only extra).
install-run: $(PY)
	$(PIP) -e ".[fast]"

# The package with the test extras, Ray, the BlueSky backend and the interop recipes' libraries
# (what the tests need).
install: $(PY)
	$(PIP) -e ".[test,bluesky,torchrl,supersuit]"

# The main job on the built-in South Austin scenario: the quick study (about 3 minutes).
demo: install-run
	$(VENV)/bin/quietsky reproduce --quick

# The default test suite (slow tests excluded; see DEVELOPERS.md).
test: install
	$(PY) -m pytest

# The wheel as a user gets it: built, checked for its licence and data files, installed into
# a fresh venv outside the repository, and run there.
test-wheel: $(PY)
	rm -rf build/wheel build/wheel-venv
	$(PY) -m pip wheel -q --no-deps -w build/wheel .
	$(PY) -c "import sys, zipfile, glob; n = zipfile.ZipFile(glob.glob('build/wheel/*.whl')[0]).namelist(); need = ['quietsky/py.typed', 'quietsky/pretrained/index.json', 'quietsky/scenario/data/south-austin.toml']; miss = [x for x in need if x not in n] + ([] if any(x.endswith('licenses/LICENSE') for x in n) else ['LICENSE']); sys.exit('wheel lacks ' + ', '.join(miss) if miss else 0)"
	python3 -m venv build/wheel-venv
	build/wheel-venv/bin/python -m pip install -q -c constraints.txt build/wheel/*.whl
	cd /tmp && $(CURDIR)/build/wheel-venv/bin/quietsky simulate --episodes 1 --num-envs 1 --quiet --out $(CURDIR)/build/wheel-run
	cd /tmp && $(CURDIR)/build/wheel-venv/bin/quietsky pretrained list

# The tests too long for the default suite (whole South Austin CLI runs, BlueSky cross-validation,
# sweeps, kills, property tests over generated scenarios); CI runs them after `make test`.
test-slow: install
	$(PY) -m pytest -m slow

# The RLlib recipe in its own venv: ray[rllib] 2.61 pins gymnasium==1.2.2 while constraints.txt
# pins 1.4.0, so it has its own lock (constraints-rllib.txt). Runs quietsky's env tests under that
# gymnasium (slow ones included) and the recipe's test.
RLLIB_VENV := .venv-rllib
RLLIB_PY := $(RLLIB_VENV)/bin/python

$(RLLIB_PY):
	python3 -m venv $(RLLIB_VENV)

install-rllib: $(RLLIB_PY)
	$(RLLIB_PY) -m pip install -q -c constraints-rllib.txt -e ".[test,rllib]"

test-rllib: install-rllib
	$(RLLIB_PY) -m pytest -m "slow or not slow" tests/env/test_gym.py tests/env/test_parallel.py \
		tests/test_interop_rllib.py

# Refresh constraints-rllib.txt: constraints.txt's pins with RLlib's gymnasium, then freeze.
lock-rllib:
	rm -rf .venv-rllib-lock && python3 -m venv .venv-rllib-lock && mkdir -p build
	sed 's/^gymnasium==.*/gymnasium==1.2.2/' constraints.txt > build/constraints-rllib.in
	.venv-rllib-lock/bin/python -m pip install -q -c build/constraints-rllib.in -e ".[test,rllib]"
	{ sed -n '1,6p' constraints-rllib.txt; \
	  .venv-rllib-lock/bin/python -m pip freeze --exclude-editable | sed 's/^torch==.*/torch==2.13.0/'; \
	} > constraints-rllib.txt.tmp && mv constraints-rllib.txt.tmp constraints-rllib.txt
	rm -rf .venv-rllib-lock

test-all: install
	$(PY) -m pytest -m "slow or not slow"

# The suite against the newest releases of everything (only torch stays pinned): drift found on
# purpose, in its own environment, not by a new user.
test-latest:
	rm -rf .venv-latest && python3 -m venv .venv-latest
	.venv-latest/bin/python -m pip install -q --upgrade -c constraints-latest.txt -e ".[test,bluesky,torchrl,supersuit]"
	.venv-latest/bin/python -m pip list 2>/dev/null | grep -i -E "^(numpy|torch|gymnasium|pettingzoo|ray|bluesky-simulator|pytest|hypothesis) "
	.venv-latest/bin/python -m pytest

# The PettingZoo conformance tests on the oldest supported PettingZoo line (1.27) as well.
test-compat:
	rm -rf .venv-compat && python3 -m venv .venv-compat
	.venv-compat/bin/python -m pip install -q -c constraints.txt -e ".[test]" && \
		.venv-compat/bin/python -m pip install -q "pettingzoo==1.27.*"
	.venv-compat/bin/python -c "import pettingzoo; print('pettingzoo', pettingzoo.__version__)"
	.venv-compat/bin/python -m pytest tests/env/test_parallel.py -s -q

# Refresh constraints.txt: resolve the newest releases (torch pinned), freeze them, then run
# `make test` to check the new pins before committing them.
lock:
	rm -rf .venv-lock && python3 -m venv .venv-lock
	.venv-lock/bin/python -m pip install -q --upgrade -c constraints-latest.txt -e ".[$(ALL_EXTRAS)]"
	{ echo "# Lock: every direct, optional and test dependency of quietsky, at the versions the"; \
	  echo "# suite last ran with (Python 3.11, Linux x86_64). Regenerate with \`make lock\`."; \
	  .venv-lock/bin/python -m pip freeze --exclude-editable | sed 's/^torch==.*/torch==2.13.0/'; \
	} > constraints.txt.tmp && mv constraints.txt.tmp constraints.txt
	rm -rf .venv-lock

# Style, types and the package's layers (pyproject.toml: [tool.ruff], [tool.mypy], [tool.importlinter]).
lint: $(PY)
	$(PIP) -e ".[dev]"
	$(VENV)/bin/ruff check . && $(VENV)/bin/ruff format --check . && $(VENV)/bin/mypy && \
		$(VENV)/bin/lint-imports

# The documentation site (mkdocs.yml, docs/*.md) into build/site; --strict fails on any broken
# link or anchor.
docs: $(PY)
	$(PIP) -e ".[docs]"
	$(VENV)/bin/mkdocs build --strict

bench: install
	$(VENV)/bin/quietsky bench env && $(VENV)/bin/quietsky bench train && \
		$(VENV)/bin/quietsky bench noise-map && $(VENV)/bin/quietsky bench sim --vs-bluesky

clean:
	rm -rf $(VENV) .venv-latest .venv-compat .venv-lock .venv-rllib build dist src/*.egg-info .pytest_cache \
		.ruff_cache
