// Demo: a spiral staircase. One step is declared as a mesh2 and placed twelve times with
// rotate and translate (the instances share the step's data); a hexagonal column, a floor.
// 12 steps x 12 + column 20 + floor 2 = 166 triangles. Written for POV-Ray 3.7.
#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { perspective location <5, 4.5, -7> look_at <0, 1.6, 0> right x*4/3 angle 48 }
light_source { <-6, 10, -5> color rgb <1, 0.95, 0.9> }
light_source { <6, 3, -8> color rgb <0.25, 0.3, 0.4> shadowless }
background { color rgb <0.08, 0.09, 0.12> }

#declare StepWidth = 1.6;
#declare StepDepth = 0.55;
#declare Rise = 0.25;
#declare Step = mesh2 {
  vertex_vectors { 8,
    <0.3, 0, -StepDepth/2>, <0.3 + StepWidth, 0, -StepDepth/2>,
    <0.3 + StepWidth, Rise/2, -StepDepth/2>, <0.3, Rise/2, -StepDepth/2>,
    <0.3, 0, StepDepth/2>, <0.3 + StepWidth, 0, StepDepth/2>,
    <0.3 + StepWidth, Rise/2, StepDepth/2>, <0.3, Rise/2, StepDepth/2> }
  face_indices { 12,
    <0, 1, 2>, <0, 2, 3>, <5, 4, 7>, <5, 7, 6>, <4, 0, 3>, <4, 3, 7>,
    <1, 5, 6>, <1, 6, 2>, <3, 2, 6>, <3, 6, 7>, <4, 5, 1>, <4, 1, 0> }
  texture { pigment { color rgb <0.75, 0.55, 0.35> } finish { ambient 0.1 diffuse 0.7 phong 0.2 } }
}
object { Step rotate y*0 translate y*0 }
object { Step rotate y*30 translate y*Rise }
object { Step rotate y*60 translate y*2*Rise }
object { Step rotate y*90 translate y*3*Rise }
object { Step rotate y*120 translate y*4*Rise }
object { Step rotate y*150 translate y*5*Rise }
object { Step rotate y*180 translate y*6*Rise }
object { Step rotate y*210 translate y*7*Rise }
object { Step rotate y*240 translate y*8*Rise }
object { Step rotate y*270 translate y*9*Rise }
object { Step rotate y*300 translate y*10*Rise }
object { Step rotate y*330 translate y*11*Rise }

// The column: a hexagonal prism of radius 0.3 (unit prism scaled into place).
mesh2 {
  vertex_vectors { 12,
    <1, 0, 0>, <0.5, 0, 0.8660254>, <-0.5, 0, 0.8660254>, <-1, 0, 0>, <-0.5, 0, -0.8660254>, <0.5, 0, -0.8660254>,
    <1, 1, 0>, <0.5, 1, 0.8660254>, <-0.5, 1, 0.8660254>, <-1, 1, 0>, <-0.5, 1, -0.8660254>, <0.5, 1, -0.8660254> }
  face_indices { 20,
    <0, 1, 7>, <0, 7, 6>, <1, 2, 8>, <1, 8, 7>, <2, 3, 9>, <2, 9, 8>,
    <3, 4, 10>, <3, 10, 9>, <4, 5, 11>, <4, 11, 10>, <5, 0, 6>, <5, 6, 11>,
    <0, 2, 1>, <0, 3, 2>, <0, 4, 3>, <0, 5, 4>,
    <6, 7, 8>, <6, 8, 9>, <6, 9, 10>, <6, 10, 11> }
  texture { pigment { color rgb <0.85, 0.85, 0.8> } finish { diffuse 0.6 specular 0.3 roughness 0.05 } }
  scale <0.3, 3.2, 0.3>
}

mesh2 {
  vertex_vectors { 4, <-6, 0, -6>, <6, 0, -6>, <6, 0, 6>, <-6, 0, 6> }
  face_indices { 2, <0, 1, 2>, <0, 2, 3> }
  texture { pigment { color rgb <0.4, 0.42, 0.45> } finish { diffuse 0.8 } }
}
