# Included by v3.pbrt.
AttributeBegin
  Translate -1 0 0
  Shape "sphere" "float radius" 0.3
AttributeEnd
