"""Reduced units and the paper's units.

Inside the engine: length in mean grain diameters d, stress in Young's modulus E, so
2D forces (per unit disk thickness) are in E d and 3D forces in E d^2; mass density is 1.

At the edges:

- 2D pressure in the paper's "units": 1 unit = ``pressure_unit_2d`` x E.  Reading of the OCR
  (Sec. III A and Fig. 3 caption): 1 unit = 5e-3 E, i.e. 1 GPa for E = 200 GPa.
- 3D pressure in GPa with the config's E (200 GPa in the paper).
"""

from __future__ import annotations


def reduced_modulus(E: float = 1.0, nu: float = 0.3) -> float:
    """E_* = E / (2 (1 - nu^2)) for two grains of the same material (below Eq. 6).

    Parameters
    ----------
    E : float
        Young's modulus of the grains (1 in reduced units).
    nu : float
        Poisson's ratio, in (-1, 0.5).

    Returns
    -------
    float
        The reduced modulus E_*, in the units of ``E``.

    Raises
    ------
    ValueError
        If ``nu`` lies outside (-1, 0.5).
    """
    if not (-1.0 < nu < 0.5):
        raise ValueError(f"Poisson's ratio must lie in (-1, 0.5), got {nu}")
    return E / (2.0 * (1.0 - nu * nu))


def pressure_to_reduced(p: float, dim: int, *, E_GPa: float = 200.0, pressure_unit_2d: float = 5e-3) -> float:
    """Pressure in the paper's units (2D: 'units'; 3D: GPa) -> p / E.

    Parameters
    ----------
    p : float
        Pressure in the paper's units: 2D 'units' of ``pressure_unit_2d`` E, 3D GPa.
    dim : int
        Dimension, 2 or 3.
    E_GPa : float
        Young's modulus in GPa (3D only; 200 GPa in the paper).
    pressure_unit_2d : float
        The paper's 2D pressure unit, in E (2D only).

    Returns
    -------
    float
        The reduced pressure p / E.

    Raises
    ------
    ValueError
        If ``dim`` is neither 2 nor 3.
    """
    if dim == 2:
        return p * pressure_unit_2d
    if dim == 3:
        return p / E_GPa
    raise ValueError(f"dim must be 2 or 3, got {dim}")


def pressure_from_reduced(p_over_E: float, dim: int, *, E_GPa: float = 200.0, pressure_unit_2d: float = 5e-3) -> float:
    """Inverse of :func:`pressure_to_reduced`.

    Parameters
    ----------
    p_over_E : float
        Reduced pressure p / E.
    dim : int
        Dimension, 2 or 3.
    E_GPa : float
        Young's modulus in GPa (3D only; 200 GPa in the paper).
    pressure_unit_2d : float
        The paper's 2D pressure unit, in E (2D only).

    Returns
    -------
    float
        Pressure in the paper's units: 2D 'units' of ``pressure_unit_2d`` E, 3D GPa.

    Raises
    ------
    ValueError
        If ``dim`` is neither 2 nor 3.
    """
    if dim == 2:
        return p_over_E / pressure_unit_2d
    if dim == 3:
        return p_over_E * E_GPa
    raise ValueError(f"dim must be 2 or 3, got {dim}")


def pressure_unit_name(dim: int, pressure_unit_2d: float = 5e-3) -> str:
    """Name of the paper's pressure unit: 2D 'unit (5e-3 E)', 3D 'GPa'.

    Parameters
    ----------
    dim : int
        Dimension, 2 or 3.
    pressure_unit_2d : float
        The paper's 2D pressure unit, in E.

    Returns
    -------
    str
        The unit's name, for axis labels and tables.
    """
    return f"unit ({pressure_unit_2d:g} E)" if dim == 2 else "GPa"


# The reduced units as named in the files' metadata (netCDF attribute ``reduced_unit``).
LENGTH_UNIT = "d (mean grain diameter)"


def force_unit(dim: int) -> str:
    """The reduced unit of a contact force: E d (2D, per unit disk thickness) or E d^2 (3D).

    Parameters
    ----------
    dim : int
        2 or 3.

    Returns
    -------
    str
        The unit's name.
    """
    return {2: "E d", 3: "E d^2"}.get(dim, "E d^(D-1)")


def reduced_attrs(unit: str) -> dict:
    """CF attributes of a quantity in a reduced unit: ``units`` = "1" (a number, as UDUNITS and
    the CF conventions read it) and the scale it is a number of in ``reduced_unit``.

    A length in d is stored as L / d, a 2D force as f / (E d): pure numbers.  The netCDF files
    carry these attributes instead of a ``units`` string such as "d" or "E d", which no UDUNITS
    parser accepts.

    Parameters
    ----------
    unit : str
        The reduced unit, e.g. :data:`LENGTH_UNIT`, ``force_unit(dim)``, "unit (0.005 E)".

    Returns
    -------
    dict
        ``{"units": "1", "reduced_unit": unit}``.
    """
    return {"units": "1", "reduced_unit": unit}
