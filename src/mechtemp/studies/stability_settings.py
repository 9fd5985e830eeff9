"""The settings of the stability cases: every value they take from the config (:class:`Settings`,
:meth:`Settings.from_config`), and :func:`default_settings`, those of the shipped config.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

from mechtemp.config import ConfigError, pressure_over_E
from mechtemp.core.units import reduced_modulus

#: keys of a size set (config ``stability.table``): grains and container width [d] of the
#: deposited 2D / 3D packings, lattice side of the lattice cases, FIRE cap of a packing case
SIZE_KEYS = ("n2d", "w2d", "n3d", "w3d", "lattice", "max_iter")


def _get(config: dict, path: str):
    """``config`` at the dotted key ``path``; a KeyError naming the path if it is absent."""
    node = config
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            raise KeyError(f"the config has no {path}")
        node = node[key]
    return node


@dataclass(frozen=True)
class Settings:
    """What the stability cases read from the config (:meth:`from_config`).  Reduced units:
    lengths in d, stresses in E.

    Attributes
    ----------
    nu : float
        material.nu (E_* through :attr:`Es`).
    unit_2d, unit_3d : float
        One unit of the paper's pressure over E: 2D ``pressure_unit_2d``, 3D 1 GPa / ``material.E_GPa``.
    tol_force, tol_stress : float
        engine.tol_force, engine.tol_stress: FIRE's tolerances [-].
    skin : float
        engine.skin: Verlet skin [d].
    history_every : int
        engine.history_every: enthalpy sampling of the packing cases [iterations].
    overlap_warn : float
        engine.overlap_warn: largest overlap before a warning [d].
    deposition : dict
        The deposition block: ``phi_start_2d`` / ``_3d`` and the protocol of the packings.
    scenes : dict
        ``"2d"``, ``"3d"``: law, polydispersity and pressures [paper units] of the scenes
        ``stability.packings.scene_2d`` / ``scene_3d``.
    n_quad_3d : int
        theory.n_quad_3d: Gauss-Legendre nodes of the 3D maxent solver.
    x_max, n_bins : float, int
        histogram.x_max, histogram.n_bins: the bins of x = f / f-bar.
    kappa_bounds : tuple
        fit.kappa_bounds.
    weighting : str
        fit.weighting (LSQ).
    n_gl : int
        fit.n_gl: Gauss-Legendre nodes per bin (LSQ).
    study : dict
        The stability block: the table's sizes and every case's parameters.
    """

    nu: float
    unit_2d: float
    unit_3d: float
    tol_force: float
    tol_stress: float
    skin: float
    history_every: int
    overlap_warn: float
    deposition: dict
    scenes: dict
    n_quad_3d: int
    x_max: float
    n_bins: int
    kappa_bounds: tuple
    weighting: str
    n_gl: int
    study: dict

    @property
    def Es(self) -> float:
        """E_* / E of two equal grains."""
        return reduced_modulus(1.0, self.nu)

    def unit(self, dim: int) -> float:
        """One unit of the paper's pressure over E.

        Parameters
        ----------
        dim : int
            Dimension, 2 (the paper's unit) or 3 (1 GPa).

        Returns
        -------
        float
        """
        return self.unit_2d if dim == 2 else self.unit_3d

    def scene(self, dim: int) -> dict:
        """The scene of the packing cases in ``dim``.

        Parameters
        ----------
        dim : int
            Dimension, 2 or 3.

        Returns
        -------
        dict
            Its ``law``, ``polydispersity`` and ``pressures`` [paper units].
        """
        return self.scenes[f"{dim}d"]

    def packing_params(self, dim: int, n: int, width: float, polydispersity: float, seed: int):
        """:class:`mechtemp.dem.deposition.PackingParams` of a packing case: the config's
        deposition block (``phi_start_<dim>d`` and the protocol), the scene's law, E_*.

        Parameters
        ----------
        dim : int
            Dimension, 2 or 3.
        n : int
            Number of grains.
        width : float
            Container width along each non-vertical axis [d].
        polydispersity : float
            Half-width of the uniform diameter distribution [-].
        seed : int
            Deposition seed.

        Returns
        -------
        PackingParams
        """
        from mechtemp.dem.deposition import PackingParams

        dep = {k: v for k, v in self.deposition.items() if not k.startswith("phi_start_")}
        return PackingParams(
            dim=dim,
            n_grains=n,
            width=(width,) * (dim - 1),
            polydispersity=polydispersity,
            phi_start=self.deposition[f"phi_start_{dim}d"],
            seed=seed,
            law=self.scene(dim)["law"],
            Es=self.Es,
            **dep,
        )

    def as_dict(self) -> dict:
        """The settings as plain data (the rule's params, the table's provenance).

        Returns
        -------
        dict
            Field -> value; ``Settings(**s.as_dict())`` gives the settings back.
        """
        return asdict(self)

    @classmethod
    def from_config(cls, config: dict) -> Settings:
        """The settings of a config (a loaded config.yaml or the workflow's).

        Parameters
        ----------
        config : dict
            Needs ``material``, ``pressure_unit_2d``, ``engine``, ``deposition``, ``theory``,
            ``histogram``, ``fit``, ``stability`` and the scenes ``stability.packings`` names.

        Returns
        -------
        Settings

        Raises
        ------
        KeyError
            A key is missing (named by its path).
        mechtemp.config.ConfigError
            ``stability.packings.scene_2d`` / ``_3d`` names no scene of that dimension.
        """
        study = _get(config, "stability")
        table = _get(config, "stability.table")
        missing = [k for k in SIZE_KEYS if k not in table]
        if missing:
            raise KeyError(f"config stability.table lacks {missing}")
        scenes = {}
        for dim in (2, 3):
            key = f"stability.packings.scene_{dim}d"
            name = _get(config, key)
            sc = config.get("scenes", {}).get(name)
            if sc is None:
                raise ConfigError(f"{key}: scene {name!r} is not defined under scenes")
            if sc["dim"] != dim:
                raise ConfigError(f"{key}: scene {name!r} is {sc['dim']}D; name a {dim}D scene")
            scenes[f"{dim}d"] = {k: sc[k] for k in ("law", "polydispersity", "pressures")}
        units = {
            "pressure_unit_2d": _get(config, "pressure_unit_2d"),
            "material": {"E_GPa": _get(config, "material.E_GPa")},
        }
        return cls(
            nu=float(_get(config, "material.nu")),
            unit_2d=pressure_over_E(units, 2, 1.0),
            unit_3d=pressure_over_E(units, 3, 1.0),
            tol_force=float(_get(config, "engine.tol_force")),
            tol_stress=float(_get(config, "engine.tol_stress")),
            skin=float(_get(config, "engine.skin")),
            history_every=int(_get(config, "engine.history_every")),
            overlap_warn=float(_get(config, "engine.overlap_warn")),
            deposition=dict(_get(config, "deposition")),
            scenes=scenes,
            n_quad_3d=int(_get(config, "theory.n_quad_3d")),
            x_max=float(_get(config, "histogram.x_max")),
            n_bins=int(_get(config, "histogram.n_bins")),
            kappa_bounds=tuple(float(b) for b in _get(config, "fit.kappa_bounds")),
            weighting=str(_get(config, "fit.weighting")),
            n_gl=int(_get(config, "fit.n_gl")),
            study=dict(study),
        )


@functools.lru_cache(maxsize=1)
def default_settings() -> Settings:
    """The settings of the shipped ``config/config.yaml`` (:func:`mechtemp.config.load_config`).

    Returns
    -------
    Settings
    """
    from mechtemp.config import load_config

    return Settings.from_config(load_config())


def settings_or_default(settings: Settings | None) -> Settings:
    """The settings a case runs with.

    Parameters
    ----------
    settings : Settings or None
        None: those of the shipped config (:func:`default_settings`).

    Returns
    -------
    Settings
    """
    return default_settings() if settings is None else settings
