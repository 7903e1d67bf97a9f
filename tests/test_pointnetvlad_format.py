import numpy as np
import pytest
from conftest import random_cloud, write_run

from clpr.data import pointnetvlad as pnv
from clpr.errors import ClprError


def test_cloud_round_trip_is_float64_4096x3(tmp_path):
    cloud = random_cloud(np.random.default_rng(0))
    path = tmp_path / "123.bin"
    pnv.write_cloud(path, cloud)
    assert path.stat().st_size == 4096 * 3 * 8
    assert np.array_equal(np.fromfile(path, np.float64).reshape(-1, 3), cloud)
    np.testing.assert_allclose(pnv.read_cloud(path), cloud, atol=1e-7)


@pytest.mark.parametrize("nbytes", [0, 4096 * 3 * 8 - 8, 4096 * 3 * 4, 4096 * 3 * 8 + 24])
def test_wrong_size_bin_names_the_file(tmp_path, nbytes):
    path = tmp_path / "bad.bin"
    path.write_bytes(b"\0" * nbytes)
    with pytest.raises(ClprError, match=r"bad\.bin: expected 98304 bytes"):
        pnv.read_cloud(path)


def test_nan_cloud_is_refused_with_point_index(tmp_path):
    cloud = random_cloud(np.random.default_rng(1))
    cloud[17, 1] = np.nan
    path = tmp_path / "nan.bin"
    path.write_bytes(cloud.astype("<f8").tobytes())
    with pytest.raises(ClprError, match=r"nan\.bin: non-finite coordinate at point 17"):
        pnv.read_cloud(path)


def test_unnormalised_and_all_zero_clouds_are_refused(tmp_path):
    big = random_cloud(np.random.default_rng(2)) * 30
    (tmp_path / "big.bin").write_bytes(big.tobytes())
    with pytest.raises(ClprError, match="outside \\[-1, 1\\]"):
        pnv.read_cloud(tmp_path / "big.bin")
    (tmp_path / "zero.bin").write_bytes(np.zeros((4096, 3)).tobytes())
    with pytest.raises(ClprError, match="all points are zero"):
        pnv.read_cloud(tmp_path / "zero.bin")


def test_write_refuses_wrong_shape(tmp_path):
    with pytest.raises(ValueError):
        pnv.write_cloud(tmp_path / "x.bin", np.zeros((100, 3)))


def test_locations_csv_round_trip(tmp_path):
    path = tmp_path / "loc.csv"
    pnv.write_locations(path, np.array([5, 9]), np.array([[1.5, 2.5], [3.0, -4.0]]))
    loc = pnv.read_locations(path)
    assert loc.timestamps.tolist() == [5, 9]
    np.testing.assert_allclose(loc.positions, [[1.5, 2.5], [3.0, -4.0]])


@pytest.mark.parametrize(
    "text, message",
    [
        ("timestamp,northing\n1,2\n", "missing column\\(s\\) easting"),
        ("timestamp,northing,easting\n1,2,3\n2,abc,4\n", "row 3: non-numeric northing 'abc'"),
        ("timestamp,northing,easting\n1,2\n", "row 2: missing value for 'easting'"),
        ("timestamp,northing,easting\nx1,2,3\n", "row 2: non-numeric timestamp 'x1'"),
        ("timestamp,northing,easting\n1,2,3\n1,4,5\n", "duplicated timestamp 1"),
        ("timestamp,northing,easting\n1,nan,3\n", "row 2: non-finite northing"),
    ],
)
def test_bad_csv_gives_one_line_error_with_row(tmp_path, text, message):
    path = tmp_path / "loc.csv"
    path.write_text(text)
    with pytest.raises(ClprError, match=message) as info:
        pnv.read_locations(path)
    assert "\n" not in str(info.value) and "loc.csv" in str(info.value)


def test_list_run_matches_rows_to_files(tmp_path):
    write_run(tmp_path, "env", "r1", [[0, 0], [5, 0], [10, 0]])
    run = pnv.list_run(tmp_path, "env", "r1", "pointcloud_20m", "pointcloud_locations_20m.csv")
    assert run.rel_paths[0] == "env/r1/pointcloud_20m/1000000.bin"
    assert len(run.rel_paths) == 3 and run.positions.shape == (3, 2)


def test_list_run_missing_scan_orphan_scan_and_empty_folder(tmp_path):
    stamps = write_run(tmp_path, "env", "r1", [[0, 0], [5, 0]])
    args = ("env", "r1", "pointcloud_20m", "pointcloud_locations_20m.csv")
    folder = tmp_path / "env/r1/pointcloud_20m"
    (folder / f"{stamps[1]}.bin").rename(folder / "999.bin")
    with pytest.raises(ClprError, match="has no scan"):
        pnv.list_run(tmp_path, *args)
    (folder / "999.bin").rename(folder / f"{stamps[1]}.bin")
    pnv.write_cloud(folder / "12345.bin", random_cloud(np.random.default_rng(0)))
    with pytest.raises(ClprError, match="12345.bin: scan has no row"):
        pnv.list_run(tmp_path, *args)
    (tmp_path / "env/r2/pointcloud_20m").mkdir(parents=True)
    (tmp_path / "env/r2/pointcloud_locations_20m.csv").write_text("timestamp,northing,easting\n")
    with pytest.raises(ClprError, match="run folder has no .bin scans"):
        pnv.list_run(tmp_path, "env", "r2", "pointcloud_20m", "pointcloud_locations_20m.csv")
