"""The Dask build: chapters as tasks on a two-worker LocalCluster give the single-machine build's bytes."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from conftest import SIMPLE_LAYOUT, write_simple_csv

pytest.importorskip("distributed")


def _outputs(out: Path) -> dict[str, bytes]:
    files = sorted(p for p in (out / "r").rglob("*")
                   if p.is_file() and (p.suffix in (".csv", ".json") and ".cache" not in p.parts))
    return {str(p.relative_to(out)): p.read_bytes() for p in files if p.name not in ("status.json",
                                                                                     ) and "status" not in p.parts}


@pytest.mark.notebook
def test_a_two_worker_cluster_builds_the_same_bytes_as_one_machine(tmp_path):
    from dask.distributed import Client, LocalCluster

    from imuchar_helpers.io.manifest import load_manifest
    from imuchar_helpers.pipeline.distributed import build_on_cluster
    from imuchar_helpers.pipeline.execute import run_chapter
    from imuchar_helpers.pipeline.plan import plan
    from imuchar_helpers.pipeline.report import merge_metrics

    write_simple_csv(tmp_path / "run.csv", n=13_000)  # 650 s at 20 Hz: long enough for chapters 02 and 05
    # the gyros alone: what is compared is the build's bytes, and each accelerometer axis would add a model fit
    (tmp_path / "simple.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT).split("[devices.imu.accel]")[0])
    manifest = tmp_path / "runs.toml"
    manifest.write_text('[[runs]]\nid = "r"\ncsv = "run.csv"\nlayout = "simple.toml"\nkind = "static"\n'
                        'chapters = ["01_static_bias", "02_allan_variance", "05_gyro_model"]\n')
    single = tmp_path / "single"
    run = load_manifest(manifest)[0]
    plan(manifest, single)  # what make report runs first (it writes the run's .run.json)
    for chapter in run.chapters:
        assert run_chapter(manifest, single, "r", chapter)
    merge_metrics(run, single / "r")

    cluster_out = tmp_path / "cluster"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        assert build_on_cluster(manifest, cluster_out, client) == 0
    assert (cluster_out / "index.html").is_file()
    a, b = _outputs(single), _outputs(cluster_out)
    assert "r/metrics.json" in a and any(k.startswith("r/tables/05_gyro_model") for k in a)
    assert a.keys() == b.keys()
    assert [k for k in a if a[k] != b[k]] == []
