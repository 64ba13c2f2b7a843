//! Plans the paper scene in a loop (for profiling):
//! `cargo run --release -p rescue-core --example plan_loop -- [MODE] [FIELD] [N] [START]`
//! (START as `x,y`; default the scenario's; `SPACING=0` shows the integration steps, `CULL=R` sets the culling radius, `DUMP=1` prints the points).
use rescue_core::flow::FlowField;
use rescue_core::planner::plan;
use rescue_core::scenario::Scenario;
use rescue_core::Vec3;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper-table2.toml"
    );
    let mut s = Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    s.planner.mode = args.get(1).map_or("surface", |s| s).parse().unwrap();
    s.planner.field = args.get(2).map_or("paper", |s| s).parse().unwrap();
    let n: usize = args.get(3).map_or(200, |s| s.parse().unwrap());
    let start = args.get(4).map_or(s.start_vec(), |a| {
        let v: Vec<f64> = a.split(',').map(|x| x.parse().unwrap()).collect();
        Vec3::new(v[0], v[1], 0.0)
    });
    if let Some(sp) = std::env::var("SPACING").ok().and_then(|v| v.parse().ok()) {
        s.planner.spacing = sp;
    }
    let mut f = FlowField::from_scenario(&s).unwrap();
    if let Some(r) = std::env::var("CULL").ok().and_then(|v| v.parse().ok()) {
        f = f.with_options(rescue_core::flow::FieldOptions {
            cull_radius: Some(r),
            ..Default::default()
        });
    }
    let t = std::time::Instant::now();
    let mut last = plan(&f, start);
    for _ in 1..n {
        last = plan(&f, start);
    }
    if std::env::var("DUMP").is_ok() {
        let c = rescue_core::metrics::point_clearances(&last.points, f.obstacles());
        for (w, c) in last.points.windows(2).zip(&c) {
            println!(
                "{:8.3} {:8.3} {:8.3} step {:.3} clearance {:.3}",
                w[0].x,
                w[0].y,
                w[0].z,
                (w[1] - w[0]).norm(),
                c
            );
        }
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / n as f64;
    let m = &last.metrics;
    println!(
        "{n} plans: {ms:.3} ms per plan (with metrics), planning {:.3} ms; reached {}, {} points, \
         length {:.2} m, min clearance {:.3} m, smoothness {:.3}, guide calls {}, stall {:?}",
        m.planning_time_s * 1e3,
        last.reached,
        last.points.len(),
        m.length,
        m.min_clearance,
        m.smoothness,
        last.escapes,
        last.stall.map(|s| s.reason)
    );
}
