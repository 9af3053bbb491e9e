"""Files in, files out: paths, whole or banded conversion, the thread pool, dask."""
