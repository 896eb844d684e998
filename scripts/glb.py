"""Binary glTF (.glb) writing for the scene generators
(scripts/make_default_scene.py, scripts/pgo/make_training_scene.py).
Standard library only."""
import json
import struct


def write_glb(path, gltf, blob):
    """Writes `gltf` (a dict) and its buffer `blob` as one .glb at `path`:
    the JSON chunk padded with spaces and the BIN chunk with zeros to 4
    bytes, as the format requires. Returns the file's size."""
    blob = bytes(blob) + b"\0" * (-len(blob) % 4)
    js = json.dumps(gltf, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    out = b"glTF" + struct.pack("<II", 2, 12 + 8 + len(js) + 8 + len(blob))
    out += struct.pack("<I", len(js)) + b"JSON" + js
    out += struct.pack("<I", len(blob)) + b"BIN\0" + blob
    path.write_bytes(out)
    return len(out)
