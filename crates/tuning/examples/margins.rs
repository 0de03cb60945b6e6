//! Prints the margins and the tuned gains of the paper's design.
fn main() {
    let d = tuning::Design::paper();
    let m = tuning::margins(&d).unwrap();
    println!("{}", m.table());
    println!("{:?}", m.warnings());
    let g = tuning::tune(&d).unwrap();
    println!("{g:?}");
    let mut t = d;
    t.gains = g;
    println!("{}", tuning::margins(&t).unwrap().table());
    let mut l = d;
    l.theta *= 0.1;
    let g = tuning::tune(&l).unwrap();
    l.gains = g;
    println!("{:.12}", tuning::margins(&l).unwrap().rho_h.value);
}
#[allow(dead_code)]
fn dbg_light() {}
