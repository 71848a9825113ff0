//! 10 000 analytic Jacobians of the paper robot at the benchmarks' moving state, for a profiler
//! (`valgrind --tool=callgrind target/release/examples/jacobian_profile`), and as many
//! right-hand-side evaluations with `rhs` as the argument: instruction counts of the two.

use naxle_benches::moving_state;
use naxle_core::{forward_dynamics, jacobians_into, Data, JacobianWork, Model, Surface, World};

fn main() {
    let model = Model::preset("paper").expect("the paper preset");
    let world = World::from(Surface::preset("loose_gravel").expect("a surface"));
    let (q, v, tau) = moving_state(&model);
    let n = model.nq + model.nv;
    let rhs = std::env::args().nth(1).as_deref() == Some("rhs");
    let mut work = JacobianWork::new(&model);
    let (mut jac, mut jtau) = (vec![0.0; n * n], vec![0.0; n * model.n_wheels]);
    let mut data = Data::new(&model);
    let mut sum = 0.0;
    for _ in 0..10_000 {
        if rhs {
            sum += forward_dynamics(&model, &mut data, &q, &v, &tau, &world).expect("rhs")[0];
        } else {
            jacobians_into(&model, &world, &q, &v, &tau, &mut work, &mut jac, &mut jtau)
                .expect("jacobians");
            sum += jac[n];
        }
    }
    println!("{sum}");
}
