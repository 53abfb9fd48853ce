# The INFANTE AUV control stack. `make demo` runs the main job, `make test` the tests.
SHELL := /bin/bash
ENV := source scripts/env.sh &&

.PHONY: setup test test-fast demo docs lint bench mutants clean check-fresh

setup:
	bash scripts/setup.sh

test: setup
	bash scripts/setup_browser.sh
	$(ENV) python -m pytest tests -q -p no:cacheprovider -n 2 --dist loadfile $(PYTEST_ARGS)

# The edit loop's tier: no test marked slow nor measured over 5 s (tests/durations.json; scripts/test_durations.py).
test-fast: setup
	$(ENV) python -m pytest tests -q -p no:cacheprovider -n 2 --dist loadfile --fast $(PYTEST_ARGS)

demo: setup
	$(ENV) python scripts/run_mission.py --scenario circle_depth --controller both --out out/demo

# The documentation site: docs/ (Sphinx + MyST, the API reference from the docstrings) -> docs/_build/html.
docs: setup
	$(ENV) python -m sphinx -b html -W --keep-going -j 2 docs docs/_build/html && echo "open docs/_build/html/index.html"

lint: setup
	$(ENV) ruff check . && hadolint Dockerfile

bench: setup
	$(ENV) python scripts/bench.py all

# The mutation run (scripts/mutants.py): one pytest run per named mutant; not part of make test.
mutants: setup
	$(ENV) python scripts/mutants.py

# The README's set-up proved on bare Debian roots (debootstrap; downloads a few hundred MB; root).
check-fresh:
	bash scripts/check_fresh_machine.sh bookworm && bash scripts/check_fresh_machine.sh trixie

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log out docs/_build docs/generated
