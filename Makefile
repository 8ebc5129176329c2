# Entry points of the project; see CONTRACT.md "Commands".
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c

VENV := .venv
PY := $(VENV)/bin/python

.PHONY: setup test demo bench clean

# Idempotent: seconds when everything is already built.
setup:
	@bash scripts/bootstrap.sh

# A random ROS_DOMAIN_ID (unless one is set) keeps parallel runs on one machine apart.
# pytest's exit code is make's: 5 ("no tests collected") fails the target too.
test: setup
	@export ROS_DOMAIN_ID="$${ROS_DOMAIN_ID:-$$(( RANDOM % 200 + 1 ))}"; \
	echo "test: ROS_DOMAIN_ID=$$ROS_DOMAIN_ID"; \
	$(PY) -m pytest test -q

demo: setup
	$(VENV)/bin/tire-enveloping demo --out out/

bench: setup
	$(PY) benchmarks/run_all.py

# Build products and outputs only; `rm -rf .venv` for a full reset.
clean:
	rm -rf build out
