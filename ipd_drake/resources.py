"""Where ipd_drake's model files live, and how Drake's parser finds them.

Models sit in the ``models/`` folder at the repository root (next to the ``ipd_drake/`` package
folder) and are described by ``models/package.xml`` as the package ``ipd_drake_models``. Scenes and
configs refer to them only through ``package://ipd_drake_models/...`` URLs, never absolute paths;
:func:`configure_parser` registers the package with a parser's ``PackageMap``.

Nothing here touches the network: the models reference no other package, and
:func:`configure_parser` only adds a local package.xml.

Installs: the wheel ships ``models/`` as the data-only package ``ipd_drake_models`` (see
setup.py), installed beside ``ipd_drake``; a checkout (editable install, or ``PYTHONPATH``) has
it as ``models/`` next to the package folder. ``IPD_DRAKE_MODELS_DIR`` overrides both.
"""

from __future__ import annotations

import importlib.util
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


def _is_models_folder(path: Path) -> bool:
    """True when ``path/package.xml`` describes the ``ipd_drake_models`` package."""
    xml = path / "package.xml"
    try:
        return xml.is_file() and f"<name>{PACKAGE_NAME}</name>" in xml.read_text("utf-8")
    except (OSError, UnicodeDecodeError):
        return False


def _candidates() -> list[tuple[Path, str]]:
    here = Path(__file__).resolve().parent.parent
    found = [(here / PACKAGE_NAME, f"the installed {PACKAGE_NAME} package"),
             (here / "models", "the models/ folder of the checkout")]
    spec = importlib.util.find_spec(PACKAGE_NAME)  # e.g. an editable install's mapping
    for location in (spec.submodule_search_locations or []) if spec is not None else []:
        found.append((Path(location), f"the {PACKAGE_NAME} package"))
    return found


def models_dir() -> Path:
    """The folder holding ``package.xml`` of ``ipd_drake_models``.

    Returns:
        ``$IPD_DRAKE_MODELS_DIR`` when set, else the installed ``ipd_drake_models`` package
        beside ``ipd_drake`` (a wheel), else ``models/`` next to the package folder (a
        checkout, an editable install).

    Raises:
        FileNotFoundError: none of them holds the package.xml of ``ipd_drake_models``.
    """
    override = os.environ.get(MODELS_DIR_ENV)
    if override:
        path = Path(override).expanduser().resolve()
        if not _is_models_folder(path):
            raise FileNotFoundError(
                f"ipd_drake models not found: ${MODELS_DIR_ENV} is {override!r}, which holds no "
                f"package.xml of {PACKAGE_NAME}; point it at the models folder or unset it")
        return path
    candidates = _candidates()
    for path, _ in candidates:
        if _is_models_folder(path):
            return path.resolve()
    looked = "; ".join(f"{path} ({what})" for path, what in candidates)
    raise FileNotFoundError(
        f"ipd_drake models not found: no package.xml of {PACKAGE_NAME} in {looked}. A wheel "
        f"ships them as the {PACKAGE_NAME} package and a checkout has them in models/ (also "
        f"from an editable install); reinstall ipd_drake, or set {MODELS_DIR_ENV} to the models "
        f"folder.")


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
