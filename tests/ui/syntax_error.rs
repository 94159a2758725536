dpmm::model! {
    model M {
        data y, x;
        sigma2 = Jeffreys;
    }
}

fn main() {}
