// Object-ID probe: write the object id; the depth buffer keeps the distance.
flat in uint v_object;
out uint f_object;

void main() {
    f_object = v_object;
}
