"""The OpenCL pipeline: device buffers and one stage object per kernel file.

    scene arrays --upload--> DeviceScene --transform--> VertexOut[n_vertices]
      --setup (count, scan, emit)--> TriSetup[n_setup]
      --bin (count, scan, fill)--> per-tile lists of setup indices, submission order
      --coarse--> those lists less what an opaque triangle covering the whole tile hides
      --raster--> depth key + setup index per pixel (opaque visibility, alpha-tested cut-outs)
      --fragments (count, scan, fill)--> per pixel, the transparent fragments in front
      --shade--> colour, view depth, source triangle id per pixel (fragments sorted, blended)
      --resolve--> (antialiasing only) the supersampled frame box-filtered to output pixels
      --readback--> the colour packed to RGB8 and copied into the Frame's image
"""
