"""dask arrays: lazy results equal the in-memory computation exactly."""

import numpy as np
import pytest

import heightnorm as hn

da = pytest.importorskip("dask.array")


@pytest.mark.parametrize("filt", list(hn.FILTERS))
@pytest.mark.parametrize("edge", list(hn.EDGES))
@pytest.mark.parametrize("shape, chunks", [((50, 61), (16, 25)), ((50, 61), (7, 11)),
                                           ((9, 13), (32, 32)), ((40, 3), (9, 1)),
                                           ((30, 30), (1, 30))])
def test_height_to_normal(rng, filt, edge, shape, chunks):
    h = rng.random(shape).astype(np.float32)
    lazy = hn.height_to_normal(da.from_array(h, chunks=chunks), filter=filt, edge=edge)
    assert isinstance(lazy, da.Array) and lazy.shape == shape + (3,)
    got = lazy.compute(scheduler="threads")
    np.testing.assert_array_equal(got, hn.height_to_normal(h, filter=filt, edge=edge))


@pytest.mark.parametrize("bits", [8, 16, 32])
@pytest.mark.parametrize("channels", [0, 3, 4])
def test_normal_map(rng, bits, channels):
    shape = (37, 45) if channels == 0 else (37, 45, channels)
    img = (rng.random(shape) * 255).astype(np.uint8)
    arr = da.from_array(img, chunks=(10, 12) + (() if channels == 0 else (1,)))
    lazy = hn.normal_map(arr, bits=bits, filter="sobel5", edge="mirror", source="max")
    assert lazy.dtype == hn.normal_map(img[:2, :2], bits=bits).dtype
    np.testing.assert_array_equal(
        lazy.compute(), hn.normal_map(img, bits=bits, filter="sobel5", edge="mirror",
                                      source="max"))


def test_bad_dask_input():
    with pytest.raises(TypeError):
        hn.height_to_normal(da.zeros((8, 8), dtype=np.uint8, chunks=4))
    with pytest.raises(ValueError, match="filter"):
        hn.height_to_normal(da.zeros((8, 8), chunks=4), filter="nope")
    nan = da.from_array(np.array([[0.0, np.nan], [0.0, 0.0]]), chunks=1)
    with pytest.raises(ValueError, match="NaN"):
        hn.height_to_normal(nan).compute()


def test_distributed_local_cluster(rng):
    distributed = pytest.importorskip("distributed")
    h = rng.random((96, 80)).astype(np.float32)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        lazy = hn.height_to_normal(da.from_array(h, chunks=(25, 30)), edge="wrap")
        got = client.compute(lazy).result()
    np.testing.assert_array_equal(got, hn.height_to_normal(h, edge="wrap"))


@pytest.mark.parametrize("edge", list(hn.EDGES))
@pytest.mark.parametrize("chunks", [(9, 7), (40, 5), (3, 3)])
@pytest.mark.parametrize("opts", [dict(blur=1.5), dict(flatten=2.0, detail=(2, 1, 0.5, 1)),
                                  dict(dequantize=True)])
def test_detail_options(rng, edge, chunks, opts):
    img = (rng.random((40, 29)) * 255).astype(np.uint8)
    lazy = hn.normal_map(da.from_array(img, chunks=chunks), edge=edge, **opts)
    np.testing.assert_array_equal(lazy.compute(), hn.normal_map(img, edge=edge, **opts))
