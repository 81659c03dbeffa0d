//! `sanso bench`: throughput of both engines on a 3-D dam break of growing size.

pub fn run_bench(_sizes: &[usize], _steps: usize, _adapter: Option<&str>, _cpu: bool) -> anyhow::Result<()> {
    anyhow::bail!("bench is being built")
}
