// Lambert shading with one directional light and ambient; optional ground grid.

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
    @location(2) m0: vec4<f32>,
    @location(3) m1: vec4<f32>,
    @location(4) m2: vec4<f32>,
    @location(5) m3: vec4<f32>,
    @location(6) n0: vec4<f32>,
    @location(7) n1: vec4<f32>,
    @location(8) n2: vec4<f32>,
    @location(9) color: vec4<f32>,
    @location(10) params: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) @interpolate(flat) params: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    let world = model * vec4<f32>(v.pos, 1.0);
    let nm = mat3x3<f32>(v.n0.xyz, v.n1.xyz, v.n2.xyz);
    var out: VertexOut;
    out.clip = g.view_proj * world;
    out.world = world.xyz;
    out.normal = nm * v.normal;
    out.color = v.color;
    out.params = v.params;
    return out;
}

@fragment
fn fs_main(frag: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    // Grid lines (used by the ground only); derivatives taken in uniform control flow.
    let spacing = max(frag.params.y, 1e-4);
    let coord = frag.world.xy / spacing;
    let fw = max(fwidth(coord), vec2<f32>(1e-5, 1e-5));
    let dist = abs(fract(coord - vec2<f32>(0.5, 0.5)) - vec2<f32>(0.5, 0.5)) / fw;
    let line = 1.0 - min(min(dist.x, dist.y), 1.0);

    var n = normalize(frag.normal);
    if (!front) {
        n = -n;
    }
    let lambert = max(dot(n, g.light_dir.xyz), 0.0);
    let rgb = frag.color.rgb * (g.shading.x + g.shading.y * lambert);
    let grid_rgb = mix(rgb, rgb * 0.72, line);
    let out_rgb = select(rgb, grid_rgb, frag.params.x > 0.5);
    return vec4<f32>(min(out_rgb, vec3<f32>(1.0, 1.0, 1.0)), frag.color.a);
}
