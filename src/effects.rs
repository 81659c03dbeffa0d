//! The scene decides the passes (DESIGN.md §3, "Effects").
//!
//! [`effects`] names the physical effects a scene calls for; [`step_passes`] turns them into the
//! ordered stages of one time step. The GPU engine builds pipelines only for these stages and the
//! CPU engine runs only these; `sanso info` prints both lists.

use crate::case::Scene;
use crate::physics::{PHASE_AIR, PHASE_SOIL, PHASE_WALL, PHASE_WATER};

/// One stage of the step. Each has a WGSL file `shaders/<name>.wgsl` and a CPU twin of the same
/// name in `src/cpu/`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Pass {
    /// Once per frame: reset the frame clock and re-arm the indirect dispatches.
    FrameBegin,
    /// First half kick and drift: v += dt/2·a, x += dt·v.
    KickDrift,
    GridClear,
    GridCount,
    GridScanBlocks,
    GridScanTop,
    GridScanApply,
    GridScatter,
    GridSortCells,
    Reorder,
    /// A frame's first step only (coupled scenes): the porosity each fluid particle sees at the
    /// step's positions, which the density loop reads for its neighbours in place of the last
    /// step's extrapolated (`cpu::coupling::fluid_porosity`).
    FluidPorosity,
    /// Fluid density loop: ρ_{n+1} = ρ_n + dt·dρ/dt with the half-step velocities (continuity
    /// and density diffusion); the walls' pressure extrapolated from the fluid (Adami et al.
    /// 2012) in their threads; in coupled scenes also the porosity φ and the water saturation
    /// S_w each particle sees. A loop of its own because the pressure force needs its result.
    FluidDensity,
    /// A coupled step's density loop where walls border the soil: [`Pass::FluidDensity`] whose
    /// walls' threads also take the soil's stress, density and ghost velocity in the walk that
    /// gathers their pressure ([`Pass::SoilWalls`]'s work, from the same inputs).
    FluidDensitySoilWalls,
    /// Fluid equation of state; the walls' density from their pressure; the porosity handed on.
    FluidPressure,
    /// The fused fluid force loop: pressure force, artificial viscosity, gravity, and on
    /// Antuono's δ-SPH the next step's density gradient (`cpu::fluid::gradient_in_forces`).
    FluidForces,
    /// A coupled step's fluid force loop: [`Pass::FluidForces`] with the drag of the soil
    /// around each fluid particle gathered in the same walk and integrated over the coming half
    /// step (the soil's acceleration read is the step before's).
    FluidForcesDrag,
    /// Gather the soil stress into the new cell order.
    ReorderSoil,
    /// Gather the density gradient the last force loop gathered into the new cell order
    /// (scenes whose force loop gathers it: `cpu::fluid::gradient_in_forces`).
    ReorderFluid,
    /// Soil strain rate and spin, Jaumann stress update and Drucker–Prager return, continuity
    /// density, artificial stress.
    SoilStress,
    /// Wall particles take stress, density and ghost velocity (in their `acc.xyz`: a wall does
    /// not move) from the soil nearby. In a coupled step the density loop's walls do it
    /// ([`Pass::FluidDensitySoilWalls`]).
    SoilWalls,
    /// Soil momentum: stress divergence, pore pressure, artificial viscosity and stress, gravity,
    /// damping.
    SoilForces,
    /// A coupled step's soil force loop: [`Pass::SoilForces`] with the drag of the fluid around
    /// each soil particle gathered in the same walk (the fluid's accelerations of this step)
    /// and integrated over the coming half step.
    SoilForcesDrag,
    /// Darcy drag between soil and fluid, integrated exactly over a half step: the
    /// accelerations the kicks apply, from the sums over the other layer around each particle,
    /// which it keeps for the next step's first kick. Its own walk only before the first kick
    /// of a frame ([`Pass::at_frame_start`]); before each step's second kick the force loops
    /// gather it ([`Pass::FluidForcesDrag`], [`Pass::SoilForcesDrag`]).
    Drag,
    /// The drag before a step's first kick, from the sums the last step's second drag kept
    /// (`cpu::coupling::drag_from_sums`): no neighbour walk.
    DragFromSums,
    /// Second half kick, the new density stored, watchdog, per-particle time-step candidates.
    Kick,
    /// Global min-reduction of the time step, clock update, stop at the frame's end.
    DtReduce,
}

impl Pass {
    pub fn name(self) -> &'static str {
        match self {
            Pass::FrameBegin => "frame_begin",
            Pass::KickDrift => "kick_drift",
            Pass::GridClear => "grid_clear",
            Pass::GridCount => "grid_count",
            Pass::GridScanBlocks => "grid_scan_blocks",
            Pass::GridScanTop => "grid_scan_top",
            Pass::GridScanApply => "grid_scan_apply",
            Pass::GridScatter => "grid_scatter",
            Pass::GridSortCells => "grid_sort_cells",
            Pass::Reorder => "reorder",
            Pass::FluidPorosity => "fluid_porosity",
            Pass::FluidDensity => "fluid_density",
            Pass::FluidDensitySoilWalls => "fluid_density_soil_walls",
            Pass::FluidPressure => "fluid_pressure",
            Pass::FluidForces => "fluid_forces",
            Pass::FluidForcesDrag => "fluid_forces_drag",
            Pass::ReorderSoil => "reorder_soil",
            Pass::ReorderFluid => "reorder_fluid",
            Pass::SoilStress => "soil_stress",
            Pass::SoilWalls => "soil_walls",
            Pass::SoilForces => "soil_forces",
            Pass::SoilForcesDrag => "soil_forces_drag",
            Pass::Drag => "drag",
            Pass::DragFromSums => "drag_from_sums",
            Pass::Kick => "kick",
            Pass::DtReduce => "dt_reduce",
        }
    }

    /// The pass a frame's first step runs in this one's place: the first drag sums over the
    /// neighbours (`drag`) where later steps reuse the last step's sums (`drag_from_sums`). A
    /// frame starts from the state between frames (a checkpoint holds no drag sums, and the
    /// host may have written or reordered particles), so a resumed run sums alike.
    pub fn at_frame_start(self) -> Pass {
        if self == Pass::DragFromSums {
            Pass::Drag
        } else {
            self
        }
    }

    /// Whether only a frame's first step runs the pass: it makes anew what the other steps
    /// carry from the step before (the porosity, extrapolated over the step), where the host
    /// may have written, moved or removed particles since (see [`Pass::at_frame_start`]).
    pub fn frame_start_only(self) -> bool {
        self == Pass::FluidPorosity
    }

    /// The pass a step runs in place of this one of the scene's list, if any: a frame's first
    /// step ([`Pass::at_frame_start`]) or another ([`Pass::frame_start_only`]).
    pub fn in_step(self, frame_start: bool) -> Option<Pass> {
        if frame_start {
            Some(self.at_frame_start())
        } else if self.frame_start_only() {
            None
        } else {
            Some(self)
        }
    }

    /// Whether the pass sums over neighbour pairs.
    pub fn walks_neighbours(self) -> bool {
        matches!(
            self,
            Pass::FluidPorosity
                | Pass::FluidDensity
                | Pass::FluidDensitySoilWalls
                | Pass::FluidForces
                | Pass::FluidForcesDrag
                | Pass::SoilStress
                | Pass::SoilWalls
                | Pass::SoilForces
                | Pass::SoilForcesDrag
                | Pass::Drag
        )
    }

    /// Every stage, in step order (frame_begin first).
    pub const ALL: [Pass; 26] = [
        Pass::FrameBegin,
        Pass::DragFromSums,
        Pass::KickDrift,
        Pass::GridClear,
        Pass::GridCount,
        Pass::GridScanBlocks,
        Pass::GridScanTop,
        Pass::GridScanApply,
        Pass::GridScatter,
        Pass::GridSortCells,
        Pass::Reorder,
        Pass::ReorderSoil,
        Pass::ReorderFluid,
        Pass::FluidPorosity,
        Pass::FluidDensity,
        Pass::FluidDensitySoilWalls,
        Pass::FluidPressure,
        Pass::FluidForces,
        Pass::FluidForcesDrag,
        Pass::SoilWalls,
        Pass::SoilStress,
        Pass::SoilForces,
        Pass::SoilForcesDrag,
        Pass::Drag,
        Pass::Kick,
        Pass::DtReduce,
    ];

    /// The reorders of the state beyond `reorder`'s, which follow it where the scene has them.
    pub const REORDERS: [Pass; 2] = [Pass::ReorderSoil, Pass::ReorderFluid];

    pub const NEIGHBOUR_GRID: [Pass; 8] = [
        Pass::GridClear,
        Pass::GridCount,
        Pass::GridScanBlocks,
        Pass::GridScanTop,
        Pass::GridScanApply,
        Pass::GridScatter,
        Pass::GridSortCells,
        Pass::Reorder,
    ];
}

/// A physical effect a scene calls for (DESIGN.md §3); `sanso info` and run.json list them by
/// [`Effect::name`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Effect {
    NeighbourGrid,
    WeaklyCompressibleFluid,
    ArtificialViscosity,
    DensityDiffusion,
    DensityGradient,
    Soil,
    /// The skeleton moves: the soil stress update and momentum (absent when every soil is
    /// held: a fixed material, a stage with `skeleton = "held"`).
    SoilDeformation,
    SoilPlasticity,
    /// The friction follows μ(I), rising with the inertial number (`tan_friction_limit`,
    /// `inertial_number_i0`, `grain_diameter`; `physics::inertial_alpha_phi`).
    InertialFriction,
    ArtificialStress,
    SettlingDamping,
    Air,
    PorousCoupling,
    PartialSaturation,
    RenormalisedContinuity,
    /// The water's partial density as its kernel sum, every water particle of one mass
    /// (`simulation.equal_mass_water`).
    SummationDensity,
    Walls,
    Gravity,
}

impl Effect {
    pub fn name(self) -> &'static str {
        match self {
            Effect::NeighbourGrid => "neighbour_grid",
            Effect::WeaklyCompressibleFluid => "weakly_compressible_fluid",
            Effect::ArtificialViscosity => "artificial_viscosity",
            Effect::DensityDiffusion => "density_diffusion",
            Effect::DensityGradient => "density_gradient",
            Effect::Soil => "soil",
            Effect::SoilDeformation => "soil_deformation",
            Effect::SoilPlasticity => "soil_plasticity",
            Effect::InertialFriction => "inertial_friction",
            Effect::ArtificialStress => "artificial_stress",
            Effect::SettlingDamping => "settling_damping",
            Effect::Air => "air",
            Effect::PorousCoupling => "porous_coupling",
            Effect::PartialSaturation => "partial_saturation",
            Effect::RenormalisedContinuity => "renormalised_continuity",
            Effect::SummationDensity => "summation_density",
            Effect::Walls => "walls",
            Effect::Gravity => "gravity",
        }
    }
}

/// Whether `scene` calls for `effect`.
pub fn has(scene: &Scene, effect: Effect) -> bool {
    effects(scene).contains(&effect)
}

/// The physical effects present in a scene, in a fixed order.
pub fn effects(scene: &Scene) -> Vec<Effect> {
    let mut phases = [false; 4];
    for m in &scene.materials[1..] {
        phases[m.phase as usize] = true;
    }
    let has_walls = scene.counts()[PHASE_WALL as usize] > 0;
    let mut e = vec![Effect::NeighbourGrid];
    let soil_layer = scene.materials[1..]
        .iter()
        .any(|m| m.soil.is_some_and(|s| s.conductivity.is_some()));
    let fluid = phases[PHASE_WATER as usize] || phases[PHASE_AIR as usize];
    let coupled = soil_layer && fluid;
    // Summed water: its density is a kernel sum, with no continuity to diffuse or renormalise.
    let summed = coupled && crate::case::equal_mass_porosity(&scene.case).is_some();
    if fluid {
        e.push(Effect::WeaklyCompressibleFluid);
        if scene.materials[1..].iter().any(|m| m.alpha > 0.0) {
            e.push(Effect::ArtificialViscosity);
        }
        if scene.case.simulation.density_diffusion > 0.0 && !summed {
            e.push(Effect::DensityDiffusion);
            if scene.case.simulation.density_diffusion_scheme
                == crate::case::DensityDiffusionScheme::Antuono
            {
                e.push(Effect::DensityGradient);
            }
        }
    }
    if phases[PHASE_SOIL as usize] {
        e.push(Effect::Soil);
        // A held skeleton has neither plasticity, artificial stress nor damping to model.
        let soils = scene.materials[1..].iter().filter_map(|m| m.soil.as_ref());
        let soils: Vec<_> = soils.filter(|m| !m.fixed).collect();
        if !soils.is_empty() {
            e.push(Effect::SoilDeformation);
        }
        if soils.iter().any(|m| !m.elastic_only) {
            e.push(Effect::SoilPlasticity);
        }
        if soils
            .iter()
            .any(|m| !m.elastic_only && m.inertial.is_some())
        {
            e.push(Effect::InertialFriction);
        }
        if soils.iter().any(|m| m.artificial_stress > 0.0) {
            e.push(Effect::ArtificialStress);
        }
        if soils.iter().any(|m| m.damping > 0.0) {
            e.push(Effect::SettlingDamping);
        }
    }
    if phases[PHASE_AIR as usize] {
        e.push(Effect::Air);
    }
    if coupled {
        e.push(Effect::PorousCoupling);
        if phases[PHASE_AIR as usize] {
            // Saturation, relative permeability and the air's drag.
            e.push(Effect::PartialSaturation);
        }
    }
    // Where water enters empty pores its partial density must follow the porosity it meets
    // (see cpu::fluid::fluid_density): on by default in coupled scenes whose soil starts with
    // empty pores. Not everywhere: in sand whose pores hold water and air interleaved it
    // changes the drainage (partial_saturation_2d: +2.2 % → +7.8 % of the cubic law's speed).
    if fluid
        && !summed
        && scene
            .case
            .simulation
            .renormalised_continuity
            .unwrap_or(coupled && scene.empty_pores)
    {
        e.push(Effect::RenormalisedContinuity);
    }
    if summed {
        e.push(Effect::SummationDensity);
    }
    if has_walls {
        e.push(Effect::Walls);
    }
    if scene.gravity.iter().any(|g| *g != 0.0) {
        e.push(Effect::Gravity);
    }
    e
}

/// The ordered stages of one step for this scene.
pub fn step_passes(scene: &Scene) -> Vec<Pass> {
    let e = effects(scene);
    let coupled = e.contains(&Effect::PorousCoupling);
    // The drag relaxes the velocities of both layers toward each other over each half kick: at
    // the step's start for its first half kick, from the sums the last step's force loops kept
    // (the particles have not moved since; a frame's first step sums anew, see
    // `Pass::at_frame_start`), and again before the second, gathered in the force loops.
    let mut p = if coupled {
        vec![Pass::DragFromSums, Pass::KickDrift]
    } else {
        vec![Pass::KickDrift]
    };
    p.extend_from_slice(&Pass::NEIGHBOUR_GRID);
    let soil = e.contains(&Effect::Soil);
    if soil {
        p.push(Pass::ReorderSoil);
    }
    if e.contains(&Effect::WeaklyCompressibleFluid) {
        p.push(Pass::ReorderFluid);
        // The density loop sums the porosity too, but reads its neighbours' from the step
        // before, extrapolated over the step; a frame's first step makes them anew.
        if coupled {
            p.push(Pass::FluidPorosity);
        }
        // A coupled step's walls take the soil's stress in the density loop's walk.
        p.push(if coupled && e.contains(&Effect::Walls) {
            Pass::FluidDensitySoilWalls
        } else {
            Pass::FluidDensity
        });
        p.push(Pass::FluidPressure);
        p.push(if coupled {
            Pass::FluidForcesDrag
        } else {
            Pass::FluidForces
        });
    }
    if soil {
        // Walls first: soil_stress reads their ghost velocity; their stress lags the soil's by
        // a step. (A coupled step's density loop did it.)
        if e.contains(&Effect::Walls) && !coupled {
            p.push(Pass::SoilWalls);
        }
        // A held skeleton keeps its stress and moves not: its walls still take the soil's
        // density and stress, which the fluid beside them reads.
        // (A held skeleton is fixed: the drag leaves it at rest, and the fluid sees it so.)
        if e.contains(&Effect::SoilDeformation) {
            p.push(Pass::SoilStress);
            p.push(if coupled {
                Pass::SoilForcesDrag
            } else {
                Pass::SoilForces
            });
        }
    }
    p.push(Pass::Kick);
    p.push(Pass::DtReduce);
    p
}

/// Whether the state holds a density gradient (`density_gradient`, (∇ρ̃, φ)): on Antuono's
/// δ-SPH the gradient the force loop of the step before gathered
/// (`cpu::fluid::gradient_in_forces`), which the checkpoint then keeps; in coupled scenes the
/// porosity (w) that the density loop writes there for itself and the force loop (a binding
/// fewer for them on the GPU).
pub fn holds_density_gradient(coupled: bool, density_gradient: bool) -> bool {
    coupled || density_gradient
}
