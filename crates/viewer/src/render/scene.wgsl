// Lit, shadowed meshes in world space: one directional light with a shadow map, an ambient
// term, and grid lines drawn on upward-facing floor surfaces.

struct Frame {
    view_proj: mat4x4<f32>,
    light_view_proj: mat4x4<f32>,
    // xyz: direction towards the light; w: ambient strength.
    light_dir: vec4<f32>,
    // xyz: camera position; w: grid spacing in metres (0 = no grid).
    camera: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
};

@vertex
fn vs_shadow(v: VertexIn) -> @builtin(position) vec4<f32> {
    return frame.light_view_proj * vec4<f32>(v.position, 1.0);
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.color = v.color;
    return out;
}

fn shadow_factor(world: vec3<f32>, n_dot_l: f32) -> f32 {
    let p = frame.light_view_proj * vec4<f32>(world, 1.0);
    let ndc = p.xyz / p.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    if (uv.x < 0.0 || uv.x > 1.0 || uv.y < 0.0 || uv.y > 1.0 || ndc.z > 1.0) {
        return 1.0;
    }
    let bias = 0.0015 + 0.004 * (1.0 - n_dot_l);
    let texel = 1.0 / vec2<f32>(textureDimensions(shadow_map));
    var lit = 0.0;
    for (var dx = -1; dx <= 1; dx++) {
        for (var dy = -1; dy <= 1; dy++) {
            lit += textureSampleCompareLevel(
                shadow_map, shadow_sampler, uv + vec2<f32>(f32(dx), f32(dy)) * texel, ndc.z - bias);
        }
    }
    return lit / 9.0;
}

@fragment
fn fs_main(v: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    // Overlays (lines, the SDF slice) carry no normal: unlit.
    if (dot(v.normal, v.normal) < 0.25) {
        return vec4<f32>(v.color, 1.0);
    }
    var n = normalize(v.normal);
    if (!front) {
        n = -n;
    }
    let l = normalize(frame.light_dir.xyz);
    let n_dot_l = max(dot(n, l), 0.0);
    let shadow = shadow_factor(v.world, n_dot_l);
    let ambient = frame.light_dir.w;
    // A little light from the camera side so faces in shadow keep their shape.
    let fill = 0.15 * max(dot(n, normalize(frame.camera.xyz - v.world)), 0.0);
    var color = v.color * (ambient + fill + (1.0 - ambient) * n_dot_l * shadow);
    let spacing = frame.camera.w;
    if (spacing > 0.0 && n.y > 0.9 && v.world.y < 0.05) {
        let g = abs(fract(v.world.xz / spacing + 0.5) - 0.5) * spacing;
        let line = 1.0 - smoothstep(0.004, 0.012, min(g.x, g.y));
        color = mix(color, color * 0.55, line);
    }
    return vec4<f32>(color, 1.0);
}
