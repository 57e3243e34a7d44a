//! Prints the motion normalisation of the root, ball and control-weight slots.
fn main() {
    let mdm = std::fs::read("weights/mdm.safetensors").unwrap();
    let (_, meta) = smg_model::weights::load_mdm(&mdm, None, &burn::tensor::Device::flex()).unwrap();
    for (name, s) in [("root", 144), ("ball_rel", 150), ("ball_vel", 153), ("ball_rot", 156), ("w", 162)] {
        let n = if name == "w" { 1 } else { 3 };
        println!("{name}: mean {:?} std {:?}", &meta.motion_norm.mean[s..s + n], &meta.motion_norm.std[s..s + n]);
    }
}
