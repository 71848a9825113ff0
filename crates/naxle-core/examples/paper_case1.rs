//! Runs the paper's case 1 and prints a summary.
use naxle_core::{simulate, ScenarioConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sc = ScenarioConfig::preset("paper-case1")?.build()?;
    let t0 = std::time::Instant::now();
    let out = simulate(&sc.model, &sc.world, sc.torque_input(), &sc.options)?;
    let wall = t0.elapsed();
    let tr = &out.trajectory;
    let k = tr.len() - 1;
    let q = tr.q_at(k);
    println!(
        "samples {} t_end {} x {:.6} y {:.6} yaw {:.6}",
        tr.len(),
        tr.t[k],
        q[0],
        q[1],
        q[5]
    );
    println!(
        "stats {:?} wall {:?} error {:?}",
        out.summary.stats, wall, out.summary.error
    );
    let res = tr.balance_residual();
    let max = res.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    println!(
        "max balance residual {max:e}; input work {:.6} dissipated {:.6}",
        tr.input_work[k], tr.dissipated[k]
    );
    for k in (0..tr.len()).step_by(250) {
        let q = tr.q_at(k);
        let v = tr.v_at(k);
        println!(
            "t {:.2} x {:.4} y {:.4} z {:.5} yaw {:.4} xd {:.4} yawd {:.4} thw {:?}",
            tr.t[k],
            q[0],
            q[1],
            q[2],
            q[5],
            v[0],
            v[5],
            &q[14..18]
        );
    }
    Ok(())
}
