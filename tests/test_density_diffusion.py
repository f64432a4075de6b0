"""Density diffusion: the Molteni & Colagrossi (2009) term and its form less the hydrostatic
part (delta_method='fourtakas', Fourtakas et al. 2019), which leaves water at rest alone."""

from __future__ import annotations

import numpy as np
import pytest

from twinsph import Scene, Simulation, cases


def test_bad_delta_method_names_the_field_and_the_value():
    with pytest.raises(ValueError, match=r"delta_method='ferrari' is not valid"):
        Scene(2, 0.01, delta_method="ferrari")


def _rates_at_rest(method: str) -> tuple[np.ndarray, np.ndarray]:
    """The density rate of a tank of water at rest in its hydrostatic density (Tait), and
    the fluid mask: at rest only the diffusion term can be non-zero."""
    sim = Simulation(cases.get("hydrostatic", 2, dx=0.025, delta_method=method),
                     backend="reference")
    particles, _ = sim.backend.state()
    assert np.abs(particles.v).max() == 0.0
    return sim.backend.derivatives()["drho"], particles.kind == 0


def test_hydrostatic_form_leaves_water_at_rest_alone():
    """The Molteni-Colagrossi term diffuses the hydrostatic density gradient where the
    kernel is cut (the free surface, the floor); less its hydrostatic part it nearly
    vanishes everywhere (measured: 39.5 against 1.05 kg/m^3/s)."""
    molteni, fluid = _rates_at_rest("molteni")
    fourtakas, _ = _rates_at_rest("fourtakas")
    largest_molteni = np.abs(molteni[fluid]).max()
    largest_fourtakas = np.abs(fourtakas[fluid]).max()
    print(f"max |drho/dt| at rest: molteni {largest_molteni:.3g}, "
          f"fourtakas {largest_fourtakas:.3g} kg/m^3/s")
    assert largest_molteni > 1.0
    # what is left: the hydrostatic difference is taken about rho0, the lattice's about rho_b
    # (a 1% effect at this depth), and the kernel cut at the surface
    assert largest_fourtakas < 0.05 * largest_molteni


def test_the_plan_names_the_form_it_runs():
    sim = Simulation(cases.get("hydrostatic", 2, dx=0.05, delta_method="fourtakas"),
                     backend="reference")
    assert "Fourtakas" in " ".join(sim.plan.terms["compute_density_pressure"])
