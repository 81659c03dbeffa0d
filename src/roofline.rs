//! The roofline of a step (`sanso bench --roofline`): for each pass, the bytes it must move per
//! particle, the neighbours it walks and the f32 arithmetic it does per pair, so that a step's
//! lower bound on a GPU of stated memory bandwidth is a number, and a measured figure on any GPU
//! is a fraction of it.
//!
//! Every figure comes from the code, not from a table kept by hand: the bytes from the stage
//! table (`gpu::stages::stage_decl`) and the buffer sizes the engine allocates
//! (`gpu::buffer_bytes`); the arithmetic from each stage's WGSL, counted in naga's IR; the
//! neighbour counts from the scene's own grid (`cpu::grid::walk_cell_rows`, the shaders' walk).

use crate::case::Scene;
use crate::cpu::CpuEngine;
use crate::effects::{step_passes, Pass};
use crate::engine::Engine;
use crate::gpu::stages::stage_decl;
use crate::model::{phase_bits, Constants, INACTIVE, MATERIAL_FIXED, MATERIAL_MASK};
use crate::physics::{is_fluid, PHASE_SOIL, PHASE_WALL};
use anyhow::Result;

/// The f32 operations of a stage's entry points, counted once per expression in naga's IR: every
/// branch counted, as if taken (a kernel's cubic and Wendland branches both); a called
/// function's body counted at each call; a loop's body once, whatever its trip count (a 3-axis
/// or 3×3 loop inside a pair is undercounted 3–9×); matrix arithmetic not at all. An estimate of
/// a pair's work within a factor of about two, not an exact count.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShaderOps {
    /// Outside the neighbour loop: per invocation.
    pub per_particle: u32,
    /// Inside the neighbour loop (the body run for each candidate slot): per pair.
    pub per_pair: u32,
}

/// Loops around a neighbour loop's body: the walk's rows (z, y and the periodic seam's two
/// parts, numbered as one) and the slots of each (`neighbour_walk` and `walk_row_range` in
/// shaders/shared/neighbours.wgsl).
const NEIGHBOUR_LOOP_DEPTH: u32 = 2;

/// f32 operations of one expression: a vector operation counts its components, `dot` of n
/// components 2n − 1, `length` 2n, `fma` and `mix` 2 and 3 per component, any other built-in 1
/// per component (a square root or an exponential counts 1, as a GPU's throughput counts it).
fn expression_ops(
    module: &naga::Module,
    info: &naga::valid::FunctionInfo,
    expr: &naga::Expression,
    handle: naga::Handle<naga::Expression>,
) -> u32 {
    use naga::{Expression as E, MathFunction as M, ScalarKind, TypeInner};
    let width = |h: naga::Handle<naga::Expression>| -> u32 {
        match info[h].ty.inner_with(&module.types) {
            TypeInner::Scalar(s) if s.kind == ScalarKind::Float => 1,
            TypeInner::Vector { size, scalar } if scalar.kind == ScalarKind::Float => *size as u32,
            _ => 0,
        }
    };
    match *expr {
        E::Binary { op, left, .. } => {
            use naga::BinaryOperator as B;
            match op {
                B::Add | B::Subtract | B::Multiply | B::Divide | B::Modulo => {
                    width(handle).max(width(left))
                }
                _ => 0,
            }
        }
        E::Unary {
            op: naga::UnaryOperator::Negate,
            ..
        } => width(handle),
        E::Math { fun, arg, .. } => {
            let n = width(arg);
            match fun {
                M::Dot => (2 * n).saturating_sub(1),
                M::Length => 2 * n,
                M::Distance => 3 * n,
                M::Normalize => 3 * n + 1,
                M::Cross => 9,
                M::Fma => 2 * n,
                M::Mix => 3 * n,
                _ => width(handle),
            }
        }
        _ => 0,
    }
}

/// The f32 operations of a function's body, into `ops[depth]` by loop depth (a called
/// function's into the caller's depth).
fn block_ops(
    module: &naga::Module,
    infos: &naga::valid::ModuleInfo,
    function: &naga::Function,
    info: &naga::valid::FunctionInfo,
    block: &naga::Block,
    depth: u32,
    ops: &mut Vec<u32>,
) {
    use naga::Statement as S;
    let add = |ops: &mut Vec<u32>, d: u32, k: u32| {
        if ops.len() <= d as usize {
            ops.resize(d as usize + 1, 0);
        }
        ops[d as usize] += k;
    };
    for st in block.iter() {
        match st {
            S::Emit(range) => {
                for h in range.clone() {
                    let k = expression_ops(module, info, &function.expressions[h], h);
                    add(ops, depth, k);
                }
            }
            S::Block(b) => block_ops(module, infos, function, info, b, depth, ops),
            S::If { accept, reject, .. } => {
                block_ops(module, infos, function, info, accept, depth, ops);
                block_ops(module, infos, function, info, reject, depth, ops);
            }
            S::Switch { cases, .. } => {
                for c in cases {
                    block_ops(module, infos, function, info, &c.body, depth, ops);
                }
            }
            S::Loop {
                body, continuing, ..
            } => {
                block_ops(module, infos, function, info, body, depth + 1, ops);
                block_ops(module, infos, function, info, continuing, depth + 1, ops);
            }
            S::Call { function: f, .. } => {
                let callee = &module.functions[*f];
                let mut inner = vec![];
                block_ops(
                    module,
                    infos,
                    callee,
                    &infos[*f],
                    &callee.body,
                    0,
                    &mut inner,
                );
                add(ops, depth, inner.iter().sum());
            }
            _ => {}
        }
    }
}

/// The f32 operations of `stage`'s entry points (see [`ShaderOps`]).
pub fn shader_ops(stage: &str) -> Result<ShaderOps> {
    let module = crate::gpu::shaders::validate(stage).map_err(|e| anyhow::anyhow!(e))?;
    module_ops(&module).map_err(|e| anyhow::anyhow!("{stage}: {e}"))
}

/// The f32 operations of a module's entry points (see [`ShaderOps`]).
pub fn module_ops(module: &naga::Module) -> Result<ShaderOps> {
    let infos = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(module)
    .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut total = ShaderOps::default();
    for (k, ep) in module.entry_points.iter().enumerate() {
        let mut ops = vec![];
        let info = infos.get_entry_point(k);
        block_ops(
            module,
            &infos,
            &ep.function,
            info,
            &ep.function.body,
            0,
            &mut ops,
        );
        for (depth, k) in ops.into_iter().enumerate() {
            if depth as u32 >= NEIGHBOUR_LOOP_DEPTH {
                total.per_pair += k;
            } else {
                total.per_particle += k;
            }
        }
    }
    Ok(total)
}

/// Whether a particle of `material` walks its neighbours in a pass (the others return before
/// the loop; see each shader's first lines).
fn walks(pass: Pass, consts: &Constants, material: usize) -> bool {
    let m = &consts.materials[material];
    let (phase, fixed) = (m.phase, m.flags & MATERIAL_FIXED != 0);
    match pass {
        // The walls' pressure is gathered by their threads of the density loop, and where air
        // shares the soil the soil's saturation by its own.
        Pass::FluidDensity | Pass::FluidDensitySoilWalls => {
            is_fluid(phase) || phase == PHASE_WALL || (phase == PHASE_SOIL && consts.unsaturated)
        }
        Pass::FluidForces | Pass::FluidForcesDrag | Pass::FluidPorosity => is_fluid(phase),
        Pass::Drag => (is_fluid(phase) || phase == PHASE_SOIL) && !fixed,
        Pass::SoilWalls => phase == PHASE_WALL,
        Pass::SoilStress | Pass::SoilForces | Pass::SoilForcesDrag => phase == PHASE_SOIL,
        _ => false,
    }
}

/// One pass of the step in the roofline.
#[derive(Clone, Debug)]
pub struct PassCost {
    pub pass: Pass,
    /// Bytes the pass moves at least, per particle: each buffer it binds, read or written
    /// once (a buffer both read and written moves twice; this counts it once).
    pub bytes_per_particle: f64,
    /// Fraction of the particles that walk their neighbours in this pass.
    pub walkers: f64,
    /// Slots a walker's loop visits (the candidates of its (2·reach + 1)^dim cells; a wall's
    /// trimmed to the cells with fluid or soil), on the mean.
    pub candidates: f64,
    /// Of those, within the support.
    pub pairs: f64,
    pub ops: ShaderOps,
}

impl PassCost {
    /// f32 operations per particle: every walker's pairs × the loop body, plus the rest.
    pub fn ops_per_particle(&self) -> f64 {
        let per_walker = self.pairs * self.ops.per_pair as f64;
        let outside = if self.pass.walks_neighbours() {
            self.walkers
        } else {
            1.0
        };
        self.walkers * per_walker + outside * self.ops.per_particle as f64
    }
}

/// The roofline of `scene`'s step at its initial state, pass by pass in step order: a step
/// after a frame's first (`Pass::in_step`).
pub fn roofline(scene: &Scene) -> Result<Vec<PassCost>> {
    let consts = Constants::from_scene(scene);
    let n = scene.n().max(1) as f64;
    let mut cpu = CpuEngine::<f32>::new(scene);
    cpu.prime()?;
    let (p, s) = (&cpu.params, &cpu.state);
    let s2 = p.support * p.support;
    let mut out = vec![];
    for pass in step_passes(scene)
        .into_iter()
        .filter_map(|p| p.in_step(false))
    {
        let decl = stage_decl(pass);
        let bytes: u64 = decl
            .bindings
            .iter()
            .map(|(b, _)| crate::gpu::buffer_bytes(&consts, *b))
            .sum();
        let (mut walkers, mut candidates, mut pairs) = (0usize, 0usize, 0usize);
        for i in 0..s.pos.len() {
            let phase = phase_bits(s.info[i][1]);
            let material = (s.info[i][1] & MATERIAL_MASK) as usize;
            if s.info[i][1] & INACTIVE != 0 || !walks(pass, &consts, material) {
                continue;
            }
            walkers += 1;
            crate::cpu::grid::walk_cell_rows(p, s, i, phase == PHASE_WALL, |slots| {
                candidates += slots.len();
                for j in slots {
                    let d = crate::cpu::grid::pair_vector(p, &s.pos[i], &s.pos[j]);
                    pairs += (crate::cpu::grid::dot3(d, d) < s2) as usize;
                }
            });
        }
        let per_walker = |k: usize| k as f64 / walkers.max(1) as f64;
        out.push(PassCost {
            pass,
            bytes_per_particle: bytes as f64 / n,
            walkers: walkers as f64 / n,
            candidates: per_walker(candidates),
            pairs: per_walker(pairs),
            ops: shader_ops(pass.name())?,
        });
    }
    Ok(out)
}

/// A GPU the roofline is drawn for.
#[derive(Clone, Copy, Debug)]
pub struct Machine {
    /// Memory bandwidth [bytes/s].
    pub bandwidth: f64,
    /// f32 throughput [operations/s] (an FMA is 2).
    pub flops: f64,
}

/// The H100 SXM's datasheet figures: 3.35 TB/s of HBM3, 67 TFLOP/s f32 (not tensor cores).
pub const H100: Machine = Machine {
    bandwidth: 3.35e12,
    flops: 6.7e13,
};

/// The roofline as a markdown table, with the step's ceilings on `m`.
pub fn roofline_table(costs: &[PassCost], m: Machine) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "| pass | walkers | B/particle ≥ | candidates | pairs | f32 ops/pair | f32 ops/particle | ops/B |"
    );
    let _ = writeln!(t, "|---|---:|---:|---:|---:|---:|---:|---:|");
    let (mut bytes, mut ops) = (0.0, 0.0);
    for c in costs {
        let o = c.ops_per_particle();
        bytes += c.bytes_per_particle;
        ops += o;
        let _ = writeln!(
            t,
            "| {} | {:.2} | {:.0} | {:.1} | {:.1} | {} | {:.0} | {:.2} |",
            c.pass.name(),
            c.walkers,
            c.bytes_per_particle,
            c.candidates,
            c.pairs,
            c.ops.per_pair,
            o,
            o / c.bytes_per_particle.max(1e-30)
        );
    }
    let _ = writeln!(
        t,
        "| **step** | | **{bytes:.0}** | | | | **{ops:.0}** | {:.2} |",
        ops / bytes
    );
    let _ = writeln!(
        t,
        "\nCeilings at {:.2} TB/s and {:.0} TFLOP/s f32: memory {:.3e} particle-steps/s \
         ({:.3} ns per particle-step), arithmetic {:.3e} particle-steps/s.",
        m.bandwidth / 1e12,
        m.flops / 1e12,
        m.bandwidth / bytes,
        1e9 * bytes / m.bandwidth,
        m.flops / ops
    );
    t
}

/// The step's lower bound on `m`: its memory traffic or its arithmetic, whichever is longer
/// [particle-steps/s].
pub fn ceiling(costs: &[PassCost], m: Machine) -> f64 {
    let bytes: f64 = costs.iter().map(|c| c.bytes_per_particle).sum();
    let ops: f64 = costs.iter().map(|c| c.ops_per_particle()).sum();
    (m.bandwidth / bytes).min(m.flops / ops)
}
