"""Reading config files: YAML with every duplicate key refused (a later key would silently win)."""

from __future__ import annotations

from pathlib import Path

import yaml

from mechtemp.config import ConfigError

#: the shipped config of a source checkout (src/mechtemp/config/ -> config/config.yaml)
DEFAULT_CONFIG = Path(__file__).resolve().parents[3] / "config" / "config.yaml"


class _StrictLoader(yaml.SafeLoader):
    """YAML's safe loader that refuses a key given twice in one mapping (PyYAML keeps the last
    silently: a second ``fit:`` block would drop the first without a word)."""


def _strict_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"key {key!r} is given twice in one mapping (lines {seen[key] + 1} and "
                f"{key_node.start_mark.line + 1}); "
                f"the second would replace the first: merge them",
                key_node.start_mark,
            )
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _strict_mapping)


def read_config_file(path: str | Path) -> dict:
    """A config file's mapping, or a :class:`ConfigError` naming the file: missing, not YAML, a
    key given twice in one mapping, empty, or not a mapping (a list or a single value).

    Parameters
    ----------
    path : str or Path
        The config file (YAML; JSON is YAML too).

    Returns
    -------
    dict
        The parsed mapping.

    Raises
    ------
    ConfigError
        If the file cannot be read as a YAML mapping, naming it and why.
    """
    f = Path(path)
    if not f.is_file():
        raise ConfigError(f"config file {f}: no such file")
    try:
        data = yaml.load(f.read_text(), Loader=_StrictLoader)  # noqa: S506 (a SafeLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {f} is not valid YAML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"config file {f} is not a text file: {exc}") from None
    if data is None:
        raise ConfigError(f"config file {f} is empty: give a mapping of config keys (config/config.yaml shows them)")
    if not isinstance(data, dict):
        kind = "a list" if isinstance(data, list) else "a single value"
        raise ConfigError(
            f"config file {f} holds {kind} ({str(data)[:60]!r}), not a mapping of config keys "
            f"(key: value lines, as config/config.yaml)"
        )
    return data


def check_config_files(paths) -> None:
    """:func:`read_config_file` of each file that exists (the Snakefile calls it on its own
    config file and on every ``--configfile``).

    Parameters
    ----------
    paths : iterable of str or Path
        Config files.
    """
    for p in paths:
        if Path(p).is_file():
            read_config_file(p)


def load_config(path: str | Path | None = None) -> dict:
    """A config file as loaded (YAML, no schema defaults): ``path``, default :data:`DEFAULT_CONFIG`.

    Parameters
    ----------
    path : str or Path, optional
        The config file (default :data:`DEFAULT_CONFIG`).

    Returns
    -------
    dict
        The parsed YAML.

    Raises
    ------
    FileNotFoundError
        If there is no file at ``path``.
    ConfigError
        If the file is not a YAML mapping (:func:`read_config_file`).
    """
    f = Path(DEFAULT_CONFIG if path is None else path)
    if not f.is_file():
        raise FileNotFoundError(
            f"no config at {f}: pass the path of a config.yaml (the shipped one is "
            f"config/config.yaml of the repository)"
        )
    return read_config_file(f)
