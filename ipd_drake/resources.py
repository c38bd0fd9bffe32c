"""Where ipd_drake's model files live, and how Drake's parser finds them.

Models sit in the ``models/`` folder at the repository root (next to the ``ipd_drake/`` package
folder) and are described by ``models/package.xml`` as the package ``ipd_drake_models``. Scenes and
configs refer to them only through ``package://ipd_drake_models/...`` URLs, never absolute paths;
:func:`configure_parser` registers the package with a parser's ``PackageMap``.

Nothing here touches the network: the models reference no other package, and
:func:`configure_parser` only adds a local package.xml.

Installation note: the package is meant to be installed editable (``pip install -e .``), so the
models folder is found relative to this file. A regular (non-editable) install does not ship
``models/``: it would have to be added as package data (or the folder pointed to with the
``IPD_DRAKE_MODELS_DIR`` environment variable); until then :func:`models_dir` raises a
:class:`FileNotFoundError` that says so.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

_logger = logging.getLogger(__name__)

#: Name of the Drake package that holds our models (see models/package.xml).
PACKAGE_NAME = "ipd_drake_models"
#: URL prefix of our models.
PACKAGE_URL_PREFIX = f"package://{PACKAGE_NAME}/"
#: Environment variable that overrides where the models folder is.
MODELS_DIR_ENV = "IPD_DRAKE_MODELS_DIR"


def models_dir() -> Path:
    """The folder holding ``package.xml`` of ``ipd_drake_models``.

    Returns:
        ``$IPD_DRAKE_MODELS_DIR`` when set, else ``<repo>/models`` (the folder next to the
        ``ipd_drake`` package folder).

    Raises:
        FileNotFoundError: no ``package.xml`` there (e.g. a non-editable install, which does not
            ship the models folder).
    """
    override = os.environ.get(MODELS_DIR_ENV)
    if override:
        path = Path(override).expanduser().resolve()
        source = f"${MODELS_DIR_ENV}"
    else:
        path = Path(__file__).resolve().parent.parent / "models"
        source = "the folder next to the ipd_drake package"
    if not (path / "package.xml").is_file():
        raise FileNotFoundError(
            f"ipd_drake models not found: no package.xml in {path} ({source}). The models/ folder "
            f"sits at the repository root and is only found from an editable install "
            f"(pip install -e .); for another kind of install ship models/ as package data or "
            f"set {MODELS_DIR_ENV} to the models folder.")
    return path


def configure_parser(parser) -> None:
    """Registers ``models/package.xml`` in ``parser.package_map()`` (idempotent).

    Args:
        parser: a ``pydrake.multibody.parsing.Parser`` (e.g. ``RobotDiagramBuilder.parser()``).

    Raises:
        FileNotFoundError: the models folder is missing (see :func:`models_dir`).
        ValueError: the parser already maps ``ipd_drake_models`` to another folder.
    """
    package_map = parser.package_map()
    path = models_dir()
    if package_map.Contains(PACKAGE_NAME):
        existing = Path(package_map.GetPath(PACKAGE_NAME)).resolve()
        if existing != path:
            raise ValueError(f"parser already maps {PACKAGE_NAME} to {existing}, not {path}")
        return
    package_map.AddPackageXml(str(path / "package.xml"))
    _logger.debug(f"registered {PACKAGE_NAME} -> {path}")


def find_resource(url_or_relative: str | os.PathLike) -> Path:
    """Resolves one of our model files to an existing local path.

    Args:
        url_or_relative: ``package://ipd_drake_models/<path>``, a path relative to the models
            folder (``robots/sawyer/sawyer.urdf``) or an absolute path.

    Returns:
        The absolute path of the file.

    Raises:
        ValueError: a ``package://`` URL of another package, or another URL scheme.
        FileNotFoundError: the file does not exist.
    """
    text = os.fspath(url_or_relative)
    if text.startswith(PACKAGE_URL_PREFIX):
        path = models_dir() / text[len(PACKAGE_URL_PREFIX):]
    elif "://" in text:
        raise ValueError(f"find_resource only resolves {PACKAGE_URL_PREFIX}... URLs and local "
                         f"paths, got {text!r}")
    elif Path(text).is_absolute():
        path = Path(text)
    else:
        path = models_dir() / text
    if not path.is_file():
        raise FileNotFoundError(f"model file not found: {text!r} (looked at {path})")
    return path.resolve()
