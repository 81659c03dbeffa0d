//! The stage table: for each stage of the step, its shader's bindings (buffer and access, in
//! `@binding` order from 1; binding 0 is the uniform `Params`), entry points and dispatch. The
//! GPU engine builds its bind groups from it, and tests/shaders.rs reflects every WGSL stage
//! with naga against it (name, element type and access of each binding), without an adapter.

use crate::effects::Pass;

/// How a stage may use a storage buffer. Keep in sync with each WGSL file's
/// `var<storage, read>` / `var<storage, read_write>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    Read,
    ReadWrite,
}

/// How a stage is dispatched: indirectly from the args buffer (so a finished frame turns the
/// remaining planned steps into no-ops), or directly.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dispatch {
    Particles,
    Cells,
    ScanBlocks,
    Single,
    Direct(u32),
}

/// The engine's storage buffers (fields of `gpu::Buffers`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Buf {
    Clock,
    Args,
    Pos,
    Vel,
    Info,
    PosTmp,
    VelTmp,
    InfoTmp,
    Acc,
    /// The accelerations the kicks apply: `AccEff` (drag-integrated) in coupled scenes, else
    /// `Acc`.
    KickAcc,
    AccEff,
    /// The other layer around each particle as a step's second drag leaves it for the next
    /// step's first (`cpu::coupling::DragSums`).
    DragVelocity,
    DragAcceleration,
    DragSurface,
    Pres,
    StressA,
    StressB,
    Porosity,
    Saturation,
    RhoLo,
    DensityGradient,
    RhoNew,
    DtCand,
    CellOf,
    CellCount,
    /// Fluid and soil particles of each cell (counted by `grid_count`), which the walls'
    /// loops read to skip the cells that hold only walls.
    CellMobile,
    CellStart,
    BlockSums,
    Sorted,
}

impl Buf {
    /// The name of the WGSL variable bound to it (scratch buffers: None, any name).
    pub fn wgsl_name(self) -> Option<&'static str> {
        use Buf::*;
        Some(match self {
            Clock => "clock",
            Args => "args",
            Pos => "pos",
            Vel => "vel",
            Info => "info",
            PosTmp | VelTmp | InfoTmp => return None,
            Acc | KickAcc => "acc",
            AccEff => "acc_eff",
            DragVelocity => "drag_velocity",
            DragAcceleration => "drag_acceleration",
            DragSurface => "drag_surface",
            Pres => "pres",
            StressA => "stress_a",
            StressB => "stress_b",
            Porosity => "porosity",
            Saturation => "saturation",
            RhoLo => "rho_lo",
            DensityGradient => "density_gradient",
            RhoNew => "rho_new",
            DtCand => "dt_cand",
            CellOf => "cell_of",
            CellCount => "cell_count",
            CellMobile => "cell_mobile",
            CellStart => "cell_start",
            BlockSums => "block_sums",
            Sorted => "sorted",
        })
    }

    /// The WGSL types a shader may give it, as naga prints them (`atomic<u32>` where a stage
    /// counts into it): the host reads and writes each buffer with one element layout.
    pub fn wgsl_types(self) -> &'static [&'static str] {
        use Buf::*;
        match self {
            Clock => &["Clock"],
            Args => &["array<u32, 12>"],
            Pos | Vel | Acc | KickAcc | AccEff | DragVelocity | DragAcceleration | DragSurface
            | Pres | StressA | StressB | DensityGradient => &["array<vec4<f32>>"],
            Info => &["array<vec2<u32>>"],
            Porosity | Saturation | RhoLo | RhoNew | DtCand => &["array<f32>"],
            CellOf | CellStart | BlockSums | Sorted => &["array<u32>"],
            CellCount | CellMobile => &["array<u32>", "array<atomic<u32>>"],
            // Scratch space of the reorders' gathers, each of one element size.
            PosTmp | VelTmp => &["array<vec4<f32>>"],
            InfoTmp => &["array<vec2<u32>>"],
        }
    }
}

/// One stage's declaration.
#[derive(Clone, Copy, Debug)]
pub struct StageDecl {
    /// Storage bindings 1, 2, … in order.
    pub bindings: &'static [(Buf, Access)],
    /// Entry points, run in order.
    pub entries: &'static [&'static str],
    pub dispatch: Dispatch,
}

/// `a` then `b`: a fused stage's bindings are its plain stage's, then what the fusion adds (the
/// shaders include one loop body, so the first bindings must stay the same).
const fn concat<const A: usize, const B: usize, const C: usize>(
    a: [(Buf, Access); A],
    b: [(Buf, Access); B],
) -> [(Buf, Access); C] {
    assert!(A + B == C);
    let mut out = [(Buf::Clock, Access::Read); C];
    let mut k = 0;
    while k < A {
        out[k] = a[k];
        k += 1;
    }
    while k < C {
        out[k] = b[k - A];
        k += 1;
    }
    out
}

const FLUID_DENSITY: [(Buf, Access); 11] = [
    (Buf::Clock, Access::ReadWrite),
    (Buf::Pos, Access::Read),
    (Buf::Vel, Access::Read),
    (Buf::Info, Access::Read),
    (Buf::CellStart, Access::Read),
    (Buf::RhoNew, Access::ReadWrite),
    (Buf::DensityGradient, Access::ReadWrite),
    (Buf::RhoLo, Access::ReadWrite),
    (Buf::Pres, Access::ReadWrite),
    (Buf::CellMobile, Access::Read),
    (Buf::Saturation, Access::ReadWrite),
];

const FLUID_DENSITY_SOIL_WALLS: [(Buf, Access); 14] = concat(
    FLUID_DENSITY,
    [
        (Buf::StressA, Access::ReadWrite),
        (Buf::StressB, Access::ReadWrite),
        // The walls' soil ghost velocity (their acc.xyz).
        (Buf::Acc, Access::ReadWrite),
    ],
);

const FLUID_FORCES: [(Buf, Access); 8] = [
    (Buf::Pos, Access::Read),
    (Buf::Vel, Access::Read),
    (Buf::Info, Access::Read),
    (Buf::CellStart, Access::Read),
    (Buf::Pres, Access::Read),
    (Buf::RhoNew, Access::Read),
    (Buf::Acc, Access::ReadWrite),
    (Buf::DensityGradient, Access::ReadWrite),
];

const SOIL_FORCES: [(Buf, Access); 8] = [
    (Buf::Pos, Access::Read),
    (Buf::Vel, Access::Read),
    (Buf::Info, Access::Read),
    (Buf::CellStart, Access::Read),
    (Buf::Pres, Access::Read),
    (Buf::StressA, Access::Read),
    (Buf::StressB, Access::Read),
    (Buf::Acc, Access::ReadWrite),
];

/// What a force loop that gathers the drag binds besides its own (keep in sync with
/// shaders/shared/drag_loop_bindings.wgsl).
const DRAG_IN_LOOP: [(Buf, Access); 6] = [
    (Buf::Clock, Access::ReadWrite),
    (Buf::AccEff, Access::ReadWrite),
    (Buf::Saturation, Access::Read),
    (Buf::DragVelocity, Access::ReadWrite),
    (Buf::DragAcceleration, Access::ReadWrite),
    (Buf::DragSurface, Access::ReadWrite),
];

const FLUID_FORCES_DRAG: [(Buf, Access); 14] = concat(FLUID_FORCES, DRAG_IN_LOOP);
const SOIL_FORCES_DRAG: [(Buf, Access); 14] = concat(SOIL_FORCES, DRAG_IN_LOOP);

/// The declaration of `pass`'s stage.
pub fn stage_decl(pass: Pass) -> StageDecl {
    use Access::*;
    use Buf::*;
    let (bindings, entries, dispatch): (
        &'static [(Buf, Access)],
        &'static [&'static str],
        Dispatch,
    ) = match pass {
        Pass::FrameBegin => (
            &[(Clock, ReadWrite), (Args, ReadWrite)],
            &["main"],
            Dispatch::Direct(1),
        ),
        Pass::KickDrift => (
            &[
                (Clock, ReadWrite),
                (Pos, ReadWrite),
                (Vel, ReadWrite),
                (KickAcc, Read),
                (Info, Read),
            ],
            &["main"],
            Dispatch::Particles,
        ),
        Pass::GridClear => (
            &[(CellCount, ReadWrite), (CellMobile, ReadWrite)],
            &["main"],
            Dispatch::Cells,
        ),
        Pass::GridCount => (
            &[
                (Pos, Read),
                (Info, ReadWrite),
                (CellOf, ReadWrite),
                (CellCount, ReadWrite),
                (Clock, ReadWrite),
                (CellMobile, ReadWrite),
            ],
            &["main"],
            Dispatch::Particles,
        ),
        Pass::GridScanBlocks => (
            &[(CellCount, Read), (BlockSums, ReadWrite)],
            &["main"],
            Dispatch::ScanBlocks,
        ),
        // One workgroup; run even when disarmed it would only rescan the same block sums,
        // but it is armed like the others.
        Pass::GridScanTop => (&[(BlockSums, ReadWrite)], &["main"], Dispatch::Single),
        Pass::GridScanApply => (
            &[(CellCount, Read), (BlockSums, Read), (CellStart, ReadWrite)],
            &["main"],
            Dispatch::ScanBlocks,
        ),
        Pass::GridScatter => (
            &[
                (CellOf, Read),
                (CellStart, Read),
                (CellCount, ReadWrite),
                (Sorted, ReadWrite),
            ],
            &["main"],
            Dispatch::Particles,
        ),
        Pass::GridSortCells => (
            &[(CellStart, Read), (Info, Read), (Sorted, ReadWrite)],
            &["main"],
            Dispatch::Cells,
        ),
        Pass::Reorder => (
            &[
                (Sorted, Read),
                (Pos, ReadWrite),
                (Vel, ReadWrite),
                (Info, ReadWrite),
                (PosTmp, ReadWrite),
                (VelTmp, ReadWrite),
                (InfoTmp, ReadWrite),
            ],
            &["gather", "copy_back"],
            Dispatch::Particles,
        ),
        Pass::FluidDensity => (&FLUID_DENSITY, &["main"], Dispatch::Particles),
        // fluid_density's bindings (shaders/shared/fluid_density_loop.wgsl), then the walls'
        // soil slots.
        Pass::FluidDensitySoilWalls => (&FLUID_DENSITY_SOIL_WALLS, &["main"], Dispatch::Particles),
        Pass::FluidPressure => (
            &[
                (Vel, ReadWrite),
                (Info, Read),
                (RhoNew, Read),
                (Pres, ReadWrite),
                (Porosity, ReadWrite),
                (Clock, ReadWrite),
                (DensityGradient, Read),
            ],
            &["main"],
            Dispatch::Particles,
        ),
        Pass::FluidForces => (&FLUID_FORCES, &["main"], Dispatch::Particles),
        // fluid_forces's bindings (one loop, shaders/shared/fluid_force_loop.wgsl), then the
        // drag's.
        Pass::FluidForcesDrag => (&FLUID_FORCES_DRAG, &["main"], Dispatch::Particles),
        Pass::FluidPorosity => (
            &[
                (Pos, Read),
                (Vel, Read),
                (Info, Read),
                (CellStart, Read),
                (Pres, ReadWrite),
            ],
            &["main"],
            Dispatch::Particles,
        ),
        Pass::Drag => (
            &[
                (Clock, ReadWrite),
                (Pos, Read),
                (Vel, Read),
                (Info, Read),
                (CellStart, Read),
                (Acc, Read),
                (AccEff, ReadWrite),
                (Saturation, Read),
                (Porosity, Read),
                (DragVelocity, ReadWrite),
                (DragAcceleration, ReadWrite),
                (DragSurface, ReadWrite),
            ],
            &["main"],
            Dispatch::Particles,
        ),
        Pass::DragFromSums => (
            &[
                (Clock, ReadWrite),
                (Vel, Read),
                (Info, Read),
                (Acc, Read),
                (AccEff, ReadWrite),
                (DragVelocity, Read),
                (DragAcceleration, Read),
                (DragSurface, Read),
            ],
            &["main"],
            Dispatch::Particles,
        ),
        Pass::ReorderSoil => (
            &[
                (Sorted, Read),
                (StressA, ReadWrite),
                (StressB, ReadWrite),
                (PosTmp, ReadWrite),
                (VelTmp, ReadWrite),
                (RhoLo, ReadWrite),
                (InfoTmp, ReadWrite),
                (Acc, ReadWrite),
                // Scratch for the accelerations (coupled scenes): the kicks' accelerations are
                // spent between the first kick and the force loops, which write them anew for
                // every particle the second kick moves.
                (AccEff, ReadWrite),
            ],
            &["gather", "copy_back"],
            Dispatch::Particles,
        ),
        // Through the scratch of `reorder`, free once it has copied back.
        Pass::ReorderFluid => (
            &[
                (Sorted, Read),
                (DensityGradient, ReadWrite),
                (PosTmp, ReadWrite),
                (Pres, ReadWrite),
                (VelTmp, ReadWrite),
            ],
            &["gather", "copy_back"],
            Dispatch::Particles,
        ),
        Pass::SoilStress => (
            &[
                (Clock, ReadWrite),
                (Pos, Read),
                (Vel, Read),
                (Info, Read),
                (CellStart, Read),
                (Pres, ReadWrite),
                (StressA, ReadWrite),
                (StressB, ReadWrite),
                // The walls' soil ghost velocity (their acc.xyz).
                (Acc, Read),
            ],
            &["main"],
            Dispatch::Particles,
        ),
        Pass::SoilWalls => (
            &[
                (Pos, Read),
                (Vel, Read),
                (Info, Read),
                (CellStart, Read),
                (Acc, ReadWrite),
                (StressA, ReadWrite),
                (StressB, ReadWrite),
                (CellMobile, Read),
            ],
            &["main"],
            Dispatch::Particles,
        ),
        Pass::SoilForces => (&SOIL_FORCES, &["main"], Dispatch::Particles),
        // soil_forces's bindings (shaders/shared/soil_force_loop.wgsl), then the drag's.
        Pass::SoilForcesDrag => (&SOIL_FORCES_DRAG, &["main"], Dispatch::Particles),
        Pass::Kick => (
            &[
                (Clock, ReadWrite),
                (Pos, Read),
                (Vel, ReadWrite),
                (KickAcc, Read),
                (Info, Read),
                (DtCand, ReadWrite),
                (RhoNew, Read),
                (StressB, Read),
            ],
            &["main"],
            Dispatch::Particles,
        ),
        // Direct: it writes the args buffer, which cannot be its own indirect source. When
        // disarmed it is idempotent (dt = 0, same candidates, stays disarmed).
        Pass::DtReduce => (
            &[(Clock, ReadWrite), (Args, ReadWrite), (DtCand, Read)],
            &["main"],
            Dispatch::Direct(1),
        ),
    };
    StageDecl {
        bindings,
        entries,
        dispatch,
    }
}
