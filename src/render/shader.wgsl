// Lambert shading with one directional light and ambient.

struct Globals {
    view_proj: mat4x4<f32>,
    // Unit vector towards the light, world frame (w unused).
    light_dir: vec4<f32>,
    // x: ambient, y: diffuse strength.
    shading: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: Globals;

struct VertexIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // Model matrix columns.
    @location(2) m0: vec4<f32>,
    @location(3) m1: vec4<f32>,
    @location(4) m2: vec4<f32>,
    @location(5) m3: vec4<f32>,
    // Normal matrix columns (xyz).
    @location(6) n0: vec4<f32>,
    @location(7) n1: vec4<f32>,
    @location(8) n2: vec4<f32>,
    @location(9) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    let nm = mat3x3<f32>(v.n0.xyz, v.n1.xyz, v.n2.xyz);
    var out: VertexOut;
    out.clip = g.view_proj * (model * vec4<f32>(v.pos, 1.0));
    out.normal = nm * v.normal;
    out.color = v.color;
    return out;
}

@fragment
fn fs_main(frag: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(frag.normal);
    if (!front) {
        n = -n;
    }
    let lambert = max(dot(n, g.light_dir.xyz), 0.0);
    let rgb = frag.color.rgb * (g.shading.x + g.shading.y * lambert);
    return vec4<f32>(min(rgb, vec3<f32>(1.0, 1.0, 1.0)), frag.color.a);
}
