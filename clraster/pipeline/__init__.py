"""The OpenCL pipeline: device buffers and one stage object per kernel file.

    scene arrays --upload--> DeviceScene --transform--> VertexOut[n_vertices]
      --setup (count, scan, emit)--> TriSetup[n_setup]
      --bin (count, scan, fill)--> per-tile lists of setup indices, submission order
      --raster--> depth key + setup index per pixel (visibility)
      --shade--> colour, view depth, source triangle id per pixel
      --resolve--> (antialiasing only) the supersampled frame box-filtered to output pixels
"""
