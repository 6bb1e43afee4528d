"""Assemble docs/benchmarks.md from the sections each benchmark writes to docs/benchmarks/.

    python benchmarks/bench_trim.py && python docs/make_benchmarks.py

(`benchmarks/bench_cli.py` writes `cli.md`: the README commands as whole processes, cold and warm.)
"""

import pathlib

HERE = pathlib.Path(__file__).parent
ORDER = ["trim", "tether", "linear", "dynamics", "study", "optimize", "cli"]


def main():
    parts = sorted((HERE / "benchmarks").glob("*.md"), key=lambda p: (ORDER.index(p.stem) if p.stem in ORDER else 99, p.stem))
    text = ["# Benchmarks", "",
            "Each benchmark in `benchmarks/` runs jaxstat beside a plain numpy/scipy implementation of the",
            "same model in the same run, on the same machine (the project's CI machine: 2 CPU cores), and",
            "reports the ratio. Compile time is reported apart from steady-state time. Timings measured while",
            "other jobs shared the machine are noisy; rerun a benchmark to refresh its section.", ""]
    for p in parts:
        text += [p.read_text().strip(), ""]
    (HERE / "benchmarks.md").write_text("\n".join(text))
    print("wrote", HERE / "benchmarks.md")


if __name__ == "__main__":
    main()
