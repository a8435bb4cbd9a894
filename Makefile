# bha_ros: every target does its own set-up first (idempotent, fast when nothing changed).
SHELL := /bin/bash
.DEFAULT_GOAL := help
PYTEST_ARGS ?=

.PHONY: help setup test demo bench lint clean

help:
	@echo "make demo   set up, then run the main job (simulated arm, bags, plots under out/demo/)"
	@echo "make test   set up, then run the test suite"
	@echo "make bench  set up, then run the benchmarks (JSON on stdout)"
	@echo "make lint   set up, then ruff (ruff.toml, every Python file) and mypy (mypy.ini)"
	@echo "make setup  only the set-up: .venv, CMake fix, colcon build of bha_msgs and bha_ros"
	@echo "make clean  remove build/, install/, log/ and out/ (keeps .venv)"

setup:
	@bash scripts/setup.sh

test: setup
	@bash scripts/run_tests.sh $(PYTEST_ARGS)

demo: setup
	@bash scripts/demo.sh

bench: setup
	@bash scripts/run_bench.sh

lint: setup
	@. scripts/env.sh && ruff check .; r=$$?; mypy; m=$$?; exit $$(( r || m ))

clean:
	rm -rf build install log out
