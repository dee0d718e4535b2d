"""What lies at a store path (a local path or any fsspec URL), read without zarr: directory
listings and zarr metadata documents. The store uses it to prove a directory is its own before
writing there, and to list items whose metadata zarr itself could not parse."""
from __future__ import annotations

import json
import posixpath

import fsspec


class MetadataError(ValueError):
    """A metadata document that exists but cannot be parsed."""


class Location:
    """The store path ``path``; keys are '/'-separated paths below it ('' is the path itself)."""

    def __init__(self, path: str):
        self.path = str(path)
        self._fs, self._root = fsspec.core.url_to_fs(self.path)

    def _full(self, key: str) -> str:
        return posixpath.join(self._root, key) if key else self._root

    def exists(self, key: str = "") -> bool:
        return bool(self._fs.exists(self._full(key)))

    def entries(self, key: str = "") -> list[str] | None:
        """Sorted names directly below ``key``; None when ``key`` is not a directory."""
        full = self._full(key)
        if not self._fs.isdir(full):
            return None
        return sorted(posixpath.basename(p.rstrip("/")) for p in self._fs.ls(full, detail=False)
                      if p.rstrip("/") != full.rstrip("/"))

    def document(self, key: str) -> dict | None:
        """The JSON object stored at ``key``; None when absent; MetadataError when unreadable."""
        full = self._full(key)
        try:
            raw = self._fs.cat_file(full)
        except (FileNotFoundError, IsADirectoryError, NotADirectoryError):
            return None
        try:
            doc = json.loads(raw)
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise MetadataError(f"{key}: not valid JSON ({exc})") from None
        if not isinstance(doc, dict):
            raise MetadataError(f"{key}: a JSON {type(doc).__name__}, not an object")
        return doc

    def group_attrs(self, key: str) -> dict | None:
        """Attributes of the zarr v3 group whose metadata is ``key``/zarr.json; None when there is
        none; MetadataError when it is not a readable group document."""
        doc = self.document(posixpath.join(key, "zarr.json") if key else "zarr.json")
        if doc is None:
            return None
        if doc.get("zarr_format") != 3 or doc.get("node_type") != "group":
            raise MetadataError(f"{key or '.'}: zarr.json is not zarr v3 group metadata")
        attrs = doc.get("attributes", {})
        if not isinstance(attrs, dict):
            raise MetadataError(f"{key or '.'}: zarr.json attributes are a {type(attrs).__name__}, not an object")
        return attrs

    def remove(self, key: str) -> None:
        """Delete the file at ``key``."""
        self._fs.rm_file(self._full(key))
