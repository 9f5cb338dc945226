fn main() {
    println!("stride");
}
