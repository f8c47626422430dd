"""SOURCE URIs: manifest:PATH and frames:DIR."""
from .frames_source import read_frames_dir
from .manifest import read_manifest
from .scene import Scene


def open_source(uri: str) -> Scene:
    kind, sep, rest = uri.partition(":")
    if not sep or not rest:
        raise ValueError(f"source '{uri}': expected manifest:PATH or frames:DIR")
    if kind == "manifest":
        return read_manifest(rest)
    if kind == "frames":
        return read_frames_dir(rest)
    raise ValueError(f"source '{uri}': unknown kind '{kind}' (manifest or frames)")
