# ops/icp_reduce: one point-to-plane ICP step's sums per workgroup.
ep_shader(NAME icp_reduce SOURCE icp_reduce.comp)
