"""What a bag says about its run, and the three places it says it.

A run's description (node parameters, mode, config file, ts, package version, …) is a
JSON-able mapping. It is stored

* in rosbag2 ``metadata.yaml`` ``custom_data`` (v9), one entry per top-level key, the
  value JSON-encoded (strings too, so every value reads back with its type); rosbags
  copies the same YAML into the MCAP ``rosbag2`` metadata record, which Foxglove lists
  under *Metadata*;
* as the first message of ``/run_info`` (``std_msgs/msg/String`` holding the JSON), which
  any viewer's raw-message panel shows and which survives a recorder that was killed
  before it could write ``metadata.yaml``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from hysteresis_control import __version__

PREFIX = "hysteresis_control."
"""Namespace of our keys in ``custom_data`` (other tools may add their own)."""


def build_run_info(metadata: Mapping[str, Any], ts: float | None) -> dict[str, Any]:
    """Complete a run description with what every bag must carry.

    Parameters
    ----------
    metadata : Mapping
        Caller's description: e.g. ``mode``, ``config_file``, ``parameters``
        (``{node_name: {param: value}}``), ``run_name``. Must be JSON-serializable.
    ts : float or None
        Sample time in seconds, if known.

    Returns
    -------
    dict
        ``metadata`` plus ``package_version`` and ``ts`` (caller's values win).
    """
    info: dict[str, Any] = {"package_version": __version__}
    if ts is not None:
        info["ts"] = float(ts)
    info.update(metadata)
    json.dumps(info)  # fail now, not at close, if something is not JSON-able
    return info


def to_custom_data(info: Mapping[str, Any]) -> dict[str, str]:
    """Encode a run description as rosbag2 ``custom_data`` entries.

    Parameters
    ----------
    info : Mapping
        Run description.

    Returns
    -------
    dict of str to str
        ``{"hysteresis_control.<key>": text}``.
    """
    return {
        PREFIX + key: json.dumps(value, sort_keys=True) for key, value in info.items()
    }


def from_custom_data(custom_data: Mapping[str, str] | None) -> dict[str, Any]:
    """Decode our entries of rosbag2 ``custom_data``.

    Parameters
    ----------
    custom_data : Mapping or None
        ``custom_data`` as read from ``metadata.yaml``.

    Returns
    -------
    dict
        Run description; a value that is not JSON (written by another tool) stays a string.
    """
    info: dict[str, Any] = {}
    for key, text in (custom_data or {}).items():
        if key.startswith(PREFIX):
            try:
                info[key[len(PREFIX) :]] = json.loads(text)
            except json.JSONDecodeError:
                info[key[len(PREFIX) :]] = text
    return info
