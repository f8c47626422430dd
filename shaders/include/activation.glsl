// Activations shared by the op shaders. ACT_* values match ep::ops::Activation.
#ifndef EP_ACTIVATION_GLSL
#define EP_ACTIVATION_GLSL

#define ACT_NONE 0
#define ACT_RELU 1
#define ACT_ELU 2
#define ACT_GELU 3
#define ACT_SIGMOID 4

// erf by Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7): GLSL has no erf.
float ep_erf(float x) {
  float s = sign(x);
  float a = abs(x);
  float t = 1.0 / (1.0 + 0.3275911 * a);
  float y = 1.0 - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t + 0.254829592) * t * exp(-a * a);
  return s * y;
}

float ep_activate(float x, uint act) {
  if (act == ACT_RELU) return max(x, 0.0);
  if (act == ACT_ELU) return x > 0.0 ? x : exp(x) - 1.0;
  if (act == ACT_GELU) return 0.5 * x * (1.0 + ep_erf(x * 0.70710678118654752));
  if (act == ACT_SIGMOID) return 1.0 / (1.0 + exp(-x));
  return x;
}

vec4 ep_activate4(vec4 v, uint act) {
  if (act == ACT_RELU) return max(v, vec4(0.0));
  if (act == ACT_NONE) return v;
  return vec4(ep_activate(v.x, act), ep_activate(v.y, act), ep_activate(v.z, act), ep_activate(v.w, act));
}

#endif
