"""``amsim`` command line: ``amsim paper`` (Table 5 reproduced) and ``amsim run`` (the SITL)."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from amsim import __version__
from amsim.params import Params, ParamsError, load_toml


def _load_params(path: Path | None) -> Params:
    if path is None:
        return Params()
    try:
        return load_toml(path)
    except ParamsError as exc:
        raise click.ClickException(str(exc)) from None


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="amsim")
def main() -> None:
    """amsim: a MAVLink SITL of the autonomous multi-environment robot (fly, drive, sail)."""


@main.command()
@click.option("--csv", "csv_dir", type=click.Path(file_okay=False, path_type=Path),
              help="write fly.csv, drive.csv, sail.csv (full time series) into DIR")
@click.option("--rrd", "rrd_path", type=click.Path(dir_okay=False, path_type=Path),
              help="write the three runs as a Rerun recording")
@click.option("--params", "params_path", type=click.Path(dir_okay=False, path_type=Path),
              help="TOML file of parameter overrides (see docs/parameters.md)")
@click.option("--run", "run_names", multiple=True, type=click.Choice(["fly", "drive", "sail"]),
              help="only this run (repeatable); default: all three")
def paper(csv_dir: Path | None, rrd_path: Path | None, params_path: Path | None,
          run_names: tuple[str, ...]) -> None:
    """Run the paper's Table 5 tests and print our figures beside the paper's."""
    from amsim import paper as paper_mod

    params = _load_params(params_path)
    runs = paper_mod.run_all(params, run_names or paper_mod.RUN_NAMES)
    click.echo(paper_mod.compare(runs))
    if csv_dir is not None:
        for run in runs:
            click.echo(f"wrote {paper_mod.write_csv(run, csv_dir)}")
    if rrd_path is not None:
        from amsim.recording import write_paper_recording

        write_paper_recording(runs, rrd_path, params)
        click.echo(f"wrote {rrd_path}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
