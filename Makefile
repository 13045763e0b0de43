# Two commands set everything up on a fresh Debian/Ubuntu machine with Python >= 3.11:
#   make demo   -- track a bundled bag, results under out/demo
#   make test   -- run every test
# `make setup` alone is idempotent (a stamp file makes reruns instant until a requirement changes).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.setup-stamp
REQS   := requirements.txt requirements-dev.txt src/golf_msgs_py/setup.py src/golf_tracking/setup.py
DEMO_BAG = $(firstword $(wildcard bags/face_on_driver bags/down_the_line bags/small_golfer))
GT     := src/golf_tracking/golf_tracking
TYPED  := src/golf_msgs_py/golf_msgs_py src/golf_msgs_py/test $(GT) src/golf_tracking/test test benchmarks
# checked apart: two modules named `setup`, and a launch file that must not see src/golf_tracking/launch
# as the `launch` package
TYPED_APART := src/golf_msgs_py/setup.py src/golf_tracking/setup.py src/golf_tracking/launch/golf_pipeline.launch.py

.PHONY: setup browser demo test lint clean

setup: $(STAMP) browser

# Headless Chromium for the report's browser test (Debian: chromium; Ubuntu: chromium-browser).
browser:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || { \
	  echo "make setup: installing chromium (headless browser of the report test)"; \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	  $$SUDO apt-get update -qq && { $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium \
	    >/dev/null 2>&1 || $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium-browser \
	    >/dev/null; }; }

$(STAMP): $(REQS)
	@if [ ! -x $(BIN)/python ]; then \
	  $(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
	    { echo "make setup: need Python >= 3.11 as $(PYTHON) (found $$($(PYTHON) --version 2>&1))"; exit 1; }; \
	  $(PYTHON) -m venv $(VENV) 2>/dev/null || { \
	    echo "make setup: python venv module missing; installing python3-venv"; \
	    if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	    $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq python3-venv && \
	    rm -rf $(VENV) && $(PYTHON) -m venv $(VENV); }; \
	fi
	$(BIN)/python -m pip install -q -r requirements-dev.txt
	$(BIN)/python -m pip install -q --no-deps -e src/golf_msgs_py -e src/golf_tracking
	@touch $(STAMP)
	@echo "make setup: ready ($$($(BIN)/python --version), $(VENV))"

demo: setup
	@bag="$(DEMO_BAG)"; \
	if [ -z "$$bag" ]; then \
	  echo "make demo: no bundled bag in bags/; generating them with bags/make_bags.sh"; \
	  PATH="$(CURDIR)/$(BIN):$$PATH" bash bags/make_bags.sh || exit 1; \
	  bag=bags/face_on_driver; \
	fi; \
	echo "make demo: golf-swing track $$bag --out out/demo"; \
	$(BIN)/golf-swing track "$$bag" --out out/demo && \
	$(BIN)/python -c 'import json; d = json.load(open("out/demo/swing.json")); \
	  pf = d["per_frame"]; \
	  m = d["metrics"]; \
	  print("swing.json: %d frames at %.1f fps; phases %s; hands in %d frames, 2-D joints in %d, 3-D in %d; %d metrics, e.g. tempo %s" % ( \
	    d["frames"], d["fps"], list(d["phases"]) or "none", sum(f["hands_px"] is not None for f in pf), \
	    sum(bool(f["joints_px"]) for f in pf), sum(f["joints_3d"] is not None for f in pf), \
	    sum(v is not None for v in m.values()), m.get("tempo_ratio")))'

test: setup
	$(BIN)/python -m pytest -q

lint: setup
	$(BIN)/ruff check src test benchmarks
	$(BIN)/mypy $(TYPED)
	@for f in $(TYPED_APART); do $(BIN)/mypy --no-namespace-packages $$f || exit 1; done

clean:
	rm -rf out build install log .pytest_cache .mypy_cache .ruff_cache
