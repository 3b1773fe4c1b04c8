"""Images out and in: frames encoded by extension (output), the PPM/PGM and PNG codecs, and
files written whole (fileio)."""
