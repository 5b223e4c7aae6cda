"""Writing files: atomic writes, JSON conversion and the HDF5 provenance header.

The lowest layer of the package: it imports nothing else from it but the
version, so the solver's outputs, the studies, the contour overlay and the
fit store all write through the same three modules:

- `atomic`: `write_atomically`, `write_text_atomically` (temporary file, then rename);
- `json_format`: `json_ready`, `json_text`, `write_json` (strict JSON, NaN -> null);
- `provenance`: `provenance_attributes` (software, version, time, command line, input hash).
"""
