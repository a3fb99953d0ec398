# Shortcuts for the scripts in scripts/ (which work without make, too).
.PHONY: run test perf bench
run:
	bash scripts/run.sh
test:
	bash scripts/test.sh
perf:
	bash scripts/perf.sh
bench:
	bash scripts/bench.sh
