//! Without any Vulkan driver the renderer must say how to install one, not fall back to GL
//! (whose llvmpipe cannot render the float label targets). Its own test binary, because it
//! hides the Vulkan drivers from the whole process.

use pdhuman_render::{
    Antialiasing, EnvironmentLibrary, MeshTopology, RenderError, Renderer, SkinAlbedo,
};

#[test]
fn missing_vulkan_driver_gives_the_install_hint() {
    // SAFETY: the only test in this binary, so no other thread reads the environment.
    unsafe {
        std::env::set_var("VK_DRIVER_FILES", "/nonexistent/pdhuman-no-driver.json");
        std::env::set_var("VK_ICD_FILENAMES", "/nonexistent/pdhuman-no-driver.json");
        std::env::set_var("XDG_RUNTIME_DIR", "/tmp");
    }
    let mesh = MeshTopology {
        vertex_count: 3,
        triangles: vec![[0, 1, 2]],
        corner_uvs: vec![[[0.0; 2]; 3]],
        triangle_parts: vec![1],
        corner_garments: Vec::new(),
        vertex_occlusion: Vec::new(),
    };
    let result = Renderer::new(
        16,
        16,
        &mesh,
        &SkinAlbedo::default(),
        &EnvironmentLibrary::procedural(),
        Antialiasing::Msaa4,
    );
    let Err(err @ RenderError::NoVulkanAdapter { .. }) = result else {
        panic!(
            "expected NoVulkanAdapter, got {:?}",
            result.map(|r| r.adapter().clone())
        );
    };
    assert!(
        err.to_string().contains("install mesa-vulkan-drivers"),
        "{err}"
    );
}
