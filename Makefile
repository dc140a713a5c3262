# Two entry points for a fresh clone: `make demo` and `make test`.
PY      ?= python3.11
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: demo test install clean system-test-deps

$(STAMP): pyproject.toml
	@command -v $(PY) >/dev/null 2>&1 || { echo "need $(PY) on PATH"; exit 2; }
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/gcscert demo

# On CI (CI=true, root) the browser for the offline-replay test comes from Debian's packages;
# elsewhere that test is skipped when no chromium is installed.
system-test-deps:
	@if [ -n "$(CI)" ] && ! command -v chromium >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
		echo "installing chromium for the replay test"; \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) || echo "chromium not installed: the replay screenshot test will be skipped"; \
	fi

test: $(STAMP) system-test-deps
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) results .pytest_cache
