import sys
n=int(sys.argv[1])
s='[model]\nname = "pwl chain"\nstructure = "chain"\n'
for i in range(n): s+=f'[[bodies]]\nname = "b{i}"\nmass = {1.0+0.3*i}\n'
for i in range(n):
    other='ground' if i==0 else f'b{i-1}'
    sw=0.01 if i%2==0 else -0.01
    s+=f'[[links]]\nname = "k{i}"\nbodies = ["b{i}", "{other}"]\nstiffness = {400.0+50*i}\ndamping = {0.8+0.1*i}\ncharacteristic = {{ kind = "piecewise", switch = {sw}, stiffness = [0.0, {1200.0+30*i}] }}\n'
s+=f'[[excitations]]\nname = "f"\nkind = "polyharmonic"\nbody = "b{n-1}"\nharmonics = [{{ amplitude = 15.0, frequency = 9.0 }}, {{ amplitude = 4.0, frequency = 23.0, phase = 0.4 }}]\n'
open('/dev/stdout','w').write(s)
