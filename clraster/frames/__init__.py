"""Many frames: jobs (one scene, one view, one set of options), camera overrides as data
(camera_spec), workers that run jobs here, in a process pool or on Dask, and turntables."""
