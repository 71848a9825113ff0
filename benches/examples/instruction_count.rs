//! Fixed work for counting instructions with valgrind, which repeats exactly where wall time on a
//! shared machine does not (docs/performance.md): `instruction_count fd` runs 100 000 forward-dynamics
//! evaluations of the paper robot, `instruction_count case` one second of paper case 1 without recording.
use naxle_core::{
    equilibrium, forward_dynamics, Data, Model, ScenarioConfig, Surface, Terrain, World,
};
fn main() {
    let which = std::env::args().nth(1).unwrap_or_default();
    if which == "fd" {
        let model = Model::preset("paper").unwrap();
        let world = World::new(Surface::preset("loose_gravel").unwrap(), Terrain::flat());
        let mut data = Data::new(&model);
        let q = equilibrium(&model, &world.terrain, 0.0, 0.0, 0.0).unwrap();
        let mut v = vec![0.0; model.nv];
        v[0] = 0.3;
        let tau = vec![1.0; model.n_wheels];
        let mut acc = 0.0;
        for k in 0..100_000 {
            v[1] = 1e-6 * k as f64;
            acc += forward_dynamics(&model, &mut data, &q, &v, &tau, &world).unwrap()[0];
        }
        println!("{acc}");
    } else {
        let mut config = ScenarioConfig::preset("paper-case1").unwrap();
        config.t_end = 1.0;
        let sc = config.build().unwrap();
        let mut traj = naxle_core::Trajectory::new(&sc.model);
        let s = naxle_core::run(
            &sc.model,
            &sc.world,
            sc.torque_input(),
            &sc.options,
            &mut traj,
        )
        .unwrap();
        println!("{:?}", s.stats);
    }
}
