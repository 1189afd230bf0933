#[test]
fn cli_goldens() {
    trycmd::TestCases::new().case("../../testdata/cli/imutraj-report/*.toml");
}
