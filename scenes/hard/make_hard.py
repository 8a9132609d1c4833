#!/usr/bin/env python3
"""Writes the generated hard-case scene files: the closed furnace (glTF, whose
materials both emit and reflect), glTF's opaque plastic on a smooth-normal
sphere inside an emitting sphere (glTF), a closed cube mesh and a coarse
sphere with smooth vertex normals (OBJ). Run from this folder; the outputs are committed."""
import base64, json, math, struct

def furnace(path, le=1.0, rho=0.5):
    # A cube [-1, 1]^3 seen from inside: 8 vertices, 12 triangles.
    v = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    idx = [i for a, b, c, d in quads for i in (a, b, c, a, c, d)]
    pos = b"".join(struct.pack("<3f", *p) for p in v)
    ind = b"".join(struct.pack("<H", i) for i in idx)
    buf = pos + ind
    doc = {
        "asset": {"version": "2.0", "generator": "snell scenes/hard/make_hard.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0.1, -0.2, 0.3]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 1.2, "znear": 0.01}}],
        # Seen from inside: glTF emits from the front face only unless doubleSided.
        "materials": [{
            "doubleSided": True,
            "emissiveFactor": [le, le, le],
            "pbrMetallicRoughness": {"baseColorFactor": [rho, rho, rho, 1], "metallicFactor": 0, "roughnessFactor": 1},
        }],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
            {"buffer": 0, "byteOffset": len(pos), "byteLength": len(ind)},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3", "min": [-1, -1, -1], "max": [1, 1, 1]},
            {"bufferView": 1, "componentType": 5123, "count": len(idx), "type": "SCALAR"},
        ],
    }
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")

def cube_obj(path):
    v = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    with open(path, "w") as f:
        f.write("# closed cube [-1, 1]^3, 12 triangles sharing 8 vertices\n")
        for p in v:
            f.write("v %d %d %d\n" % p)
        for a, b, c, d in quads:
            f.write("f %d %d %d\nf %d %d %d\n" % (a + 1, b + 1, c + 1, a + 1, c + 1, d + 1))

def sphere_mesh(rings, segments, radius):
    """Positions, unit normals and 0-based triangle indices of a UV sphere."""
    verts = [(0, 1, 0)]
    for i in range(1, rings):
        t = math.pi * i / rings
        for j in range(segments):
            p = 2 * math.pi * j / segments
            verts.append((math.sin(t) * math.cos(p), math.cos(t), math.sin(t) * math.sin(p)))
    verts.append((0, -1, 0))
    ring = lambda i, j: 1 + (i - 1) * segments + j % segments
    idx = []
    for j in range(segments):
        idx += [0, ring(1, j + 1), ring(1, j)]
        idx += [len(verts) - 1, ring(rings - 1, j), ring(rings - 1, j + 1)]
    for i in range(1, rings - 1):
        for j in range(segments):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)
            idx += [a, b, c, a, c, d]
    pos = [tuple(radius * x for x in v) for v in verts]
    return pos, verts, idx

def coarse_sphere(path, rings=6, segments=8):
    verts, _, idx = sphere_mesh(rings, segments, 1.0)
    faces = [tuple(i + 1 for i in idx[k:k + 3]) for k in range(0, len(idx), 3)]
    with open(path, "w") as f:
        f.write("# unit sphere, %d triangles, smooth vertex normals (= positions)\n" % len(faces))
        for p in verts:
            f.write("v %.6f %.6f %.6f\n" % p)
        for p in verts:
            f.write("vn %.6f %.6f %.6f\n" % p)
        for a, b, c in faces:
            f.write("f %d//%d %d//%d %d//%d\n" % (a, a, b, b, c, c))

def plastic_in_emitter(path, base=0.7, roughness=0.67):
    """glTF's own opaque plastic on a smooth-normal sphere inside an emitting
    sphere (emissive 1, base colour black: a light that does not reflect)."""
    meshes, views, accessors, buf = [], [], [], b""
    for pos, nrm, idx, material in [
        sphere_mesh(6, 8, 1.0) + (0,),
        sphere_mesh(12, 16, 10.0) + (1,),
    ]:
        parts = [b"".join(struct.pack("<3f", *p) for p in pos),
                 b"".join(struct.pack("<3f", *n) for n in nrm),
                 b"".join(struct.pack("<H", i) for i in idx)]
        first = len(accessors)
        for k, part in enumerate(parts):
            views.append({"buffer": 0, "byteOffset": len(buf), "byteLength": len(part)})
            if k == 0:
                lo = [min(p[c] for p in pos) for c in range(3)]
                hi = [max(p[c] for p in pos) for c in range(3)]
                accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(pos), "type": "VEC3", "min": lo, "max": hi})
            elif k == 1:
                accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(nrm), "type": "VEC3"})
            else:
                accessors.append({"bufferView": len(views) - 1, "componentType": 5123, "count": len(idx), "type": "SCALAR"})
            buf += part
        meshes.append({"primitives": [{"attributes": {"POSITION": first, "NORMAL": first + 1}, "indices": first + 2, "material": material}]})
    doc = {
        "asset": {"version": "2.0", "generator": "snell scenes/hard/make_hard.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [{"mesh": 0}, {"mesh": 1}, {"camera": 0, "translation": [0, 0, 3.2]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "aspectRatio": 1.0, "znear": 0.01}}],
        "materials": [
            {"name": "plastic", "pbrMetallicRoughness": {"baseColorFactor": [base, base, base, 1], "metallicFactor": 0, "roughnessFactor": roughness}},
            {"name": "emitter", "doubleSided": True, "emissiveFactor": [1, 1, 1], "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}},
        ],
        "meshes": meshes,
        "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
        "bufferViews": views,
        "accessors": accessors,
    }
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")

furnace("furnace.gltf")
plastic_in_emitter("plastic-in-emitter.gltf")
cube_obj("cube.obj")
coarse_sphere("coarse-sphere.obj")
