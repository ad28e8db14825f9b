#[test]
fn baselines() {
    for id in vtools::catalog::ids(vtools::Group::Original) {
        let a = vtools::agent::Agent::new(vtools::catalog::load(id).unwrap(), vtools::agent::Model::Ssup, Default::default(), 0).unwrap();
        eprintln!("{id:14} {:?}", a.baseline());
    }
}
